#!/usr/bin/env bash
# The paper's protocol end to end on the ShapeNet-layout fixture, as a user runs it:
#   rayonet prepare --onet (ONet tree + ShapeNet v1 meshes -> our format), rayonet train on
#   that, rayonet eval --onet on the ONet tree and eval --data on the prepared copy.
# Usage: test_shapenet_cli.sh RAYONET SOURCE_DIR
set -euo pipefail
rayonet=$1
tree=$2/tests/fixtures/shapenet_tiny
config=$2/configs/ci-tiny.json
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$rayonet" prepare --onet "$tree/onet" --meshes "$tree/shapenet_v1" --rays 300 --threads 2 "$work/data" | tee "$work/prepare.txt"
grep -q "2 prepared, 0 already done, 0 failed" "$work/prepare.txt"

"$rayonet" train --data "$work/data" --out "$work/run" --config "$config" --steps 4 --batch 2 --val-every 2 \
  --set train.checkpoint_every=2 --set train.log_every=1 --set train.val_rays_per_image=256
test -f "$work/run/best.safetensors"

eval_args=(--model "$work/run/best.safetensors" --resolution 16 --grid 24 --surface-samples 2000)
"$rayonet" eval --onet "$tree/onet" "${eval_args[@]}" --json "$work/onet.json" --csv "$work/onet.csv" | tee "$work/onet.txt"
# The papers' order (airplane before car), named; both objects evaluated, none failed.
awk 'NR == 2 && $1 == "airplane" && $2 == 1 && $3 == 0 { ok++ } NR == 3 && $1 == "car" && $2 == 1 && $3 == 0 { ok++ }
     END { exit ok == 2 ? 0 : 1 }' "$work/onet.txt"
grep -q '"layout": "onet"' "$work/onet.json"
grep -q '"name": "airplane"' "$work/onet.json"
test "$(wc -l < "$work/onet.csv")" -eq 3

"$rayonet" eval --data "$work/data" "${eval_args[@]}" | tee "$work/data.txt"
# The prepared copy holds the same images, cameras, points and point clouds: the same table.
cmp "$work/onet.txt" "$work/data.txt"

# A model listed in the split but absent, and one with a truncated points.npz: each reported
# with its file, the others still evaluated, exit 1.
cp -r "$tree/onet" "$work/onet"
printf 'box0\nabsent0\n' > "$work/onet/02958343/test.lst"
truncate -s 100 "$work/onet/02691156/sphere0/points.npz"
if "$rayonet" eval --onet "$work/onet" "${eval_args[@]}" > "$work/absent.txt" 2> "$work/absent.err"; then
  echo "eval --onet exited 0 with a listed model absent" >&2
  exit 1
fi
grep -q "02958343/absent0: listed in 02958343/test.lst but its folder '$work/onet/02958343/absent0' is missing" "$work/absent.err"
grep -q "02691156/sphere0: npz: '$work/onet/02691156/sphere0/points.npz' cannot be opened" "$work/absent.err"
awk '$1 == "car" && $2 == 2 && $3 == 1 { ok++ } $1 == "airplane" && $2 == 1 && $3 == 1 { ok++ }
     END { exit ok == 2 ? 0 : 1 }' "$work/absent.txt"
echo "shapenet end to end: ok"

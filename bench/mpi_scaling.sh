#!/usr/bin/env bash
# Data-parallel scaling on one machine (docs/BENCHMARKS.md#data-parallel-training-mpi):
# the full-size network, B = 8 images x 1024 rays, `rayonet train` in one process (all cores,
# then one PoCL thread) and under `mpirun -np 2` (one PoCL thread per rank), with the step
# breakdown each run prints. Usage: bench/mpi_scaling.sh RAYONET DATA_DIR [STEPS]
set -euo pipefail
rayonet=$1 data=$2 steps=${3:-8}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
common=(train --data "$data" --batch 8 --rays 1024 --steps "$steps" --val-every 100000 --val-images 1
        --set train.log_every=1 --set train.checkpoint_every=100000 --set train.val_rays_per_image=1024 --workers 1)
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
run() {  # name, command...
  local name=$1; shift
  echo "== $name"
  "$@" 2>&1 | grep -E "per step|forward =|ranks:|finished" || true
  python3 - "$out/$name/log.jsonl" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if '"loss"' in l]
rates = [r["images_per_s"] for r in rows[2:]]  # after 2 warm-up steps
rates.sort()
print(f"images/s over steps 3..{len(rows)}: median {rates[len(rates)//2]:.2f} (min {rates[0]:.2f}, max {rates[-1]:.2f})")
PY
  echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
}
run n1-all-threads "$rayonet" "${common[@]}" --out "$out/n1-all-threads"
run n1-one-thread env POCL_MAX_PTHREAD_COUNT=1 "$rayonet" "${common[@]}" --out "$out/n1-one-thread"
run n2-sync env POCL_MAX_PTHREAD_COUNT=1 mpirun -np 2 --oversubscribe "$rayonet" "${common[@]}" --out "$out/n2-sync"
run n2-rank env POCL_MAX_PTHREAD_COUNT=1 mpirun -np 2 --oversubscribe "$rayonet" "${common[@]}" --batchnorm rank \
  --out "$out/n2-rank"

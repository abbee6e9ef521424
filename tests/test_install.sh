#!/usr/bin/env bash
# Installs rayonet to a temporary prefix, builds examples/reconstruct_image against it as an
# outside project would (find_package(rayonet) through CMAKE_PREFIX_PATH), and runs it on an
# image rendered by the installed tool with a checkpoint made from the tiny parity fixture; then
# checks that the bundled model is installed and that the installed tool finds it by itself.
# Usage: test_install.sh CMAKE BUILD_DIR SOURCE_DIR CXX_COMPILER
set -euo pipefail
cmake="$1"
build="$2"
src="$3"
cxx="$4"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
prefix="$tmp/prefix"

"$cmake" --install "$build" --prefix "$prefix" > /dev/null
# The public headers only: everything else stays behind the pimpl.
headers="$(cd "$prefix/include" && find . -type f | sort | tr '\n' ' ')"
if [ "$headers" != "./rayonet/rayonet.hpp ./rayonet/reconstruct_options.hpp ./rayonet/version.hpp " ]; then
  echo "unexpected installed headers: $headers"; exit 1
fi

"$cmake" -S "$src/examples/reconstruct_image" -B "$tmp/example" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_PREFIX_PATH="$prefix" > /dev/null
grep -qx "rayonet_DIR:PATH=$prefix/.*" "$tmp/example/CMakeCache.txt" || { echo "rayonet was not found in $prefix"; exit 1; }
"$cmake" --build "$tmp/example" -j2 > /dev/null

# A checkpoint of the tiny config: the fixture's initial state_dict ("param.*") and its config.
python3 - "$src/tests/fixtures/tiny_model_parity.safetensors" "$tmp/model.safetensors" <<'PY'
import json, struct, sys
with open(sys.argv[1], "rb") as f:
    header = json.loads(f.read(struct.unpack("<Q", f.read(8))[0]))
    data = f.read()
out, blobs, offset = {"__metadata__": {"config": header["__metadata__"]["config"]}}, [], 0
for name, t in sorted(header.items()):
    if not name.startswith("param."):
        continue
    begin, end = t["data_offsets"]
    out[name[len("param."):]] = {"dtype": t["dtype"], "shape": t["shape"], "data_offsets": [offset, offset + end - begin]}
    blobs.append(data[begin:end])
    offset += end - begin
text = json.dumps(out).encode()
with open(sys.argv[2], "wb") as f:
    f.write(struct.pack("<Q", len(text)) + text + b"".join(blobs))
PY

# A 137 x 137 render of a procedural chair, by the installed tool.
"$prefix/bin/rayonet" synth "$tmp/meshes" --per-category 1 --categories chair > /dev/null
"$prefix/bin/rayonet" prepare "$tmp/meshes" "$tmp/data" --views 1 --rays 16 --eval-points 64 --threads 1 > /dev/null
image="$(find "$tmp/data" -name '00.png' | head -n 1)"

"$tmp/example/reconstruct_image" "$tmp/model.safetensors" "$image" "$tmp/chair.obj" | tee "$tmp/out.txt"
grep -Eq ": [1-9][0-9]* vertices, [1-9][0-9]* faces$" "$tmp/out.txt" || { echo "no mesh reported"; exit 1; }
faces="$(grep -c '^f ' "$tmp/chair.obj")"
grep -Eq " $faces faces$" "$tmp/out.txt" || { echo "$tmp/chair.obj has $faces faces, not what was reported"; exit 1; }

# The bundled model is installed, and the installed tool finds it without --model.
cmp "$src/models/rayonet-demo.safetensors" "$prefix/share/rayonet/models/rayonet-demo.safetensors" \
  || { echo "the bundled model is not installed in $prefix/share/rayonet/models"; exit 1; }
env -u RAYONET_MODEL "$prefix/bin/rayonet" reconstruct "$image" -o "$tmp/default.obj" --resolution 8 --grid 16 \
  2> "$tmp/default.err" > /dev/null
grep -q "^model $prefix/share/rayonet/models/rayonet-demo.safetensors on " "$tmp/default.err" \
  || { echo "the installed tool did not use the installed model:"; cat "$tmp/default.err"; exit 1; }

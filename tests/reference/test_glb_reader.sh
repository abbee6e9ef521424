#!/usr/bin/env bash
# `rayonet reconstruct` to .glb, read back by pygltflib (an independent glTF 2.0 reader) and
# checked against the .obj of the same reconstruction: the same triangles, positions turned
# into glTF's frame (y -> -y, z -> -z), min/max, unit normals, indices in range. Needs
# pygltflib: set RAYONET_PYTHON to a Python that has it; skipped (exit 77) otherwise.
# Usage: test_glb_reader.sh RAYONET_BINARY SOURCE_DIR
set -euo pipefail
rayonet="$1"
src="$2"
py="${RAYONET_PYTHON:-python3}"
if ! "$py" -c "import pygltflib" 2>/dev/null; then
  echo "pygltflib is not importable by $py: skipped"
  exit 77
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
args=(reconstruct "$src/examples/images/chair.png" --model "$src/models/rayonet-demo.safetensors" --resolution 32)
"$rayonet" "${args[@]}" -o "$tmp/chair.glb"
# No extension: --format names it (chair.obj).
"$rayonet" "${args[@]}" -o "$tmp/chair" --format obj
"$py" - "$tmp/chair.glb" "$tmp/chair.obj" <<'PY'
import math, struct, sys
import pygltflib

glb_path, obj_path = sys.argv[1:]
with open(glb_path, "rb") as f:
    raw = f.read()
magic, version, length = struct.unpack_from("<4sII", raw)
assert magic == b"glTF" and version == 2 and length == len(raw), (magic, version, length, len(raw))

g = pygltflib.GLTF2().load(glb_path)
assert g.asset.version == "2.0", g.asset.version
assert g.asset.generator.startswith("rayonet "), g.asset.generator
assert g.scenes[g.scene].nodes == [0] and g.nodes[0].mesh == 0
prim = g.meshes[0].primitives[0]
assert prim.mode == pygltflib.TRIANGLES
blob = g.binary_blob()
assert len(g.buffers) == 1 and g.buffers[0].byteLength == len(blob)

def read(index, fmt, width):
    a = g.accessors[index]
    v = g.bufferViews[a.bufferView]
    start = v.byteOffset + (a.byteOffset or 0)
    n = a.count * width
    assert start + 4 * n <= v.byteOffset + v.byteLength <= len(blob)
    return a, struct.unpack_from("<%d%s" % (n, fmt), blob, start)

pa, pos = read(prim.attributes.POSITION, "f", 3)
na, nrm = read(prim.attributes.NORMAL, "f", 3)
ia, idx = read(prim.indices, "I", 1)
assert pa.componentType == pygltflib.FLOAT and pa.type == "VEC3" and na.type == "VEC3"
assert ia.componentType == pygltflib.UNSIGNED_INT and ia.type == "SCALAR"
assert g.bufferViews[pa.bufferView].target == pygltflib.ARRAY_BUFFER
assert g.bufferViews[ia.bufferView].target == pygltflib.ELEMENT_ARRAY_BUFFER
n = pa.count
assert n > 100 and na.count == n and ia.count % 3 == 0
for k in range(3):
    assert pa.min[k] == min(pos[k::3]) and pa.max[k] == max(pos[k::3]), k
assert all(0 <= i < n for i in idx)
for i in range(n):
    assert abs(math.sqrt(sum(c * c for c in nrm[3 * i:3 * i + 3])) - 1) < 1e-5, i

verts, faces = [], []
for line in open(obj_path):
    t = line.split()
    if t and t[0] == "v":
        verts.append(tuple(float(x) for x in t[1:4]))
    elif t and t[0] == "f":
        faces.append(tuple(int(x.split("/")[0]) - 1 for x in t[1:4]))
# The OBJ is in the camera frame (y down, z forward); glTF is y up, z toward the viewer.
assert len(verts) == n, (len(verts), n)
for i, (x, y, z) in enumerate(verts):
    gx, gy, gz = pos[3 * i:3 * i + 3]
    assert abs(gx - x) < 1e-6 and abs(gy + y) < 1e-6 and abs(gz + z) < 1e-6, (i, verts[i], pos[3 * i:3 * i + 3])
def canonical(f):
    k = f.index(min(f))
    return f[k:] + f[:k]
assert sorted(canonical(tuple(idx[3 * t:3 * t + 3])) for t in range(ia.count // 3)) == sorted(map(canonical, faces))
print("glb ok: %d vertices, %d triangles, min %s max %s" % (n, ia.count // 3, pa.min, pa.max))
PY

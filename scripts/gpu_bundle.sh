#!/usr/bin/env bash
# Packs what bench/gpu_check.sh needs on a machine without rayonet's dependencies (a CUDA
# image of another distribution, no package registry) into one folder, build-gpu/ by default:
# the rayonet tool and test binaries and every shared library they load, glibc's loader and
# libc included, so that they run there through the carried loader whatever the host's glibc.
#
#   bash scripts/gpu_bundle.sh [BUILD_DIR] [OUT_DIR]     (defaults: build, build-gpu)
#
# OUT_DIR then holds rayonet-bundle.tar.xz (bin/, lib/, manifest.txt) and a copy of the
# manifest; the whole closure is ~230 MB unpacked (OpenCV's imgcodecs alone pulls in GDAL and
# its codecs), so it travels compressed. The kernels are embedded in the binaries; the
# bundled model and the test fixtures are tracked files and travel with the working tree.
# The OpenCL driver is not carried: the host's (NVIDIA's libnvidia-opencl.so.1, or PoCL when
# standing in) is loaded by the carried ICD loader, libOpenCL.so.1 of ocl-icd.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
out=${2:-build-gpu}
limit_mib=64  # what the GPU machine's copy of the working tree may carry besides tracked files

for bin in rayonet rayonet_tests; do
  [[ -x "$build/bin/$bin" ]] || { echo "gpu_bundle: $build/bin/$bin is missing: build first" >&2; exit 1; }
done
source_dir=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$build/CMakeCache.txt")

stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
mkdir -p "$stage/bin" "$stage/lib"
cp "$build/bin/rayonet" "$build/bin/rayonet_tests" "$stage/bin/"

# Every library the binaries load, under the name they ask for (ldd resolves the whole
# closure); the loader under its usual name. glibc's other libraries are added whether or not
# the binaries name them: the host's OpenCL driver links them, and a libdl or libpthread of the
# host's glibc beside our libc would mix two glibc versions in one process.
libs=$(ldd "$stage/bin/rayonet" "$stage/bin/rayonet_tests")
if grep -q 'not found' <<< "$libs"; then
  echo "gpu_bundle: libraries not found on this machine:" >&2
  grep 'not found' <<< "$libs" | sort -u >&2
  exit 1
fi
while read -r name arrow path _; do
  if [[ "$arrow" == "=>" && "$path" == /* ]]; then
    cp -L "$path" "$stage/lib/$name"
  elif [[ "$name" == */ld-linux-x86-64.so.2 ]]; then
    cp -L "$name" "$stage/lib/ld-linux-x86-64.so.2"
  fi
done <<< "$libs"
libc_dir=$(dirname "$(sed -n 's/^\s*libc.so.6 => \(\S*\).*/\1/p' <<< "$libs" | head -1)")
for name in libc.so.6 libm.so.6 libdl.so.2 libpthread.so.0 librt.so.1 libresolv.so.2 libgcc_s.so.1; do
  [[ -e "$stage/lib/$name" ]] || cp -L "$libc_dir/$name" "$stage/lib/$name"
done
[[ -e "$stage/lib/ld-linux-x86-64.so.2" && -e "$stage/lib/libOpenCL.so.1" ]] \
  || { echo "gpu_bundle: no loader or libOpenCL.so.1 among the binaries' libraries" >&2; exit 1; }

{
  echo "rayonet $("$stage/bin/rayonet" --version | sed 's/^rayonet //')"
  echo "commit $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- . ':!build*' || echo ' (with uncommitted changes)')"
  echo "built_on $(. /etc/os-release && echo "$PRETTY_NAME"), glibc $(getconf GNU_LIBC_VERSION | cut -d' ' -f2)"
  echo "source_dir $source_dir"
  echo "date $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "unpacked_bytes $(du -sb "$stage" | cut -f1)"
  echo "libraries $(ls "$stage/lib" | wc -l)"
  (cd "$stage/lib" && ls)
} > "$stage/manifest.txt"

rm -rf "$out"
mkdir -p "$out"
echo "gpu_bundle: compressing $(du -sh "$stage" | cut -f1) (a few minutes on 2 cores)" >&2
tar -C "$stage" -cf - bin lib manifest.txt | xz -T0 -6 > "$out/rayonet-bundle.tar.xz"
cp "$stage/manifest.txt" "$out/manifest.txt"
size=$(du -cb "$out" | tail -1 | cut -f1)
echo "packed_bytes $size" >> "$out/manifest.txt"
echo "gpu_bundle: $out: $((size / 1024 / 1024)) MiB ($size bytes) packed, $(sed -n 's/^unpacked_bytes //p' \
  "$out/manifest.txt") bytes unpacked, $(sed -n 's/^libraries //p' "$out/manifest.txt") libraries" >&2
if (( size > limit_mib * 1024 * 1024 )); then
  echo "gpu_bundle: $out is over the ${limit_mib} MiB that can be carried" >&2
  exit 1
fi

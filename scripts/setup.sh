#!/usr/bin/env bash
# Installs every build and run dependency of rayonet from Debian 12 packages.
# Idempotent: packages already present are left as they are.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git python3
  # The Python package (pip install .) and the Python checks CI installs from PyPI (pygltflib):
  # a venv, and the headers the extension module builds with.
  python3-dev python3-venv
  # OpenCL: the ICD loader, headers, and PoCL as the CPU device everywhere.
  ocl-icd-opencl-dev opencl-headers opencl-clhpp-headers pocl-opencl-icd clinfo
  # Oclgrind, the OpenCL simulator: kernels checked for data races and uninitialised reads
  # (ctest -L oclgrind).
  oclgrind
  # Host math, images, meshes.
  libeigen3-dev libopencv-dev libopenmesh-dev libnanoflann-dev
  # .npz archives (the ONet / 3D-R2N2 ShapeNet layout).
  libzip-dev
  # Command line and JSON (instead of hand-written parsers).
  libcli11-dev nlohmann-json3-dev
  # Tests and benchmarks; OpenBLAS is the benchmark reference only.
  libgtest-dev libgmock-dev libbenchmark-dev libopenblas-dev
  # Data-parallel training across processes and machines (mpirun -np N rayonet train).
  libopenmpi-dev openmpi-bin
  # Fuzzing the file readers (fuzz/, CI's fuzz stage): clang 14 with libFuzzer and the sanitizers.
  clang libclang-rt-14-dev
  # scripts/gpu_bundle.sh: the bundle carried to a GPU machine is a tar.xz.
  xz-utils
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages already installed"
  exit 0
fi

echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"

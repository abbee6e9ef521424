#!/usr/bin/env bash
# Converts a torchvision-format ResNet-18 state dict with random weights (written by PyTorch)
# with tools/convert_torchvision_resnet18.py, then has the C++ side load it as the encoder
# init. Needs torch: set RAYONET_PYTHON to a Python that has it; skipped (exit 77) otherwise.
# Usage: test_converter.sh SOURCE_DIR TEST_BINARY
set -euo pipefail
src="$1"
tests="$2"
py="${RAYONET_PYTHON:-python3}"
if ! "$py" -c "import torch, safetensors" 2>/dev/null; then
  echo "torch and safetensors are not importable by $py: skipped"
  exit 77
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
PYTHONPATH="$src/tests/reference" "$py" - "$tmp/resnet18.pth" <<'PY'
import sys
import torch
from rayonet_reference import ResNet18Trunk

torch.manual_seed(0)
trunk = ResNet18Trunk([64, 128, 256, 512])  # torchvision's key layout
state = trunk.state_dict()
for k, v in state.items():
    if v.is_floating_point():
        v.normal_()
state["fc.weight"] = torch.randn(1000, 512)  # torchvision's classifier, dropped by the converter
state["fc.bias"] = torch.randn(1000)
torch.save(state, sys.argv[1])
PY
"$py" "$src/tools/convert_torchvision_resnet18.py" "$tmp/resnet18.pth" "$tmp/encoder.safetensors"
# The converter rejects what is not a ResNet-18.
"$py" - "$tmp/bad.pth" <<'PY'
import sys, torch
torch.save({"features.0.weight": torch.zeros(3)}, sys.argv[1])
PY
if "$py" "$src/tools/convert_torchvision_resnet18.py" "$tmp/bad.pth" "$tmp/bad.safetensors" 2>/dev/null; then
  echo "converter accepted a state dict that is not ResNet-18"; exit 1
fi
RAYONET_ENCODER_INIT="$tmp/encoder.safetensors" "$tests" --gtest_filter='EncoderInit.*' --gtest_also_run_disabled_tests

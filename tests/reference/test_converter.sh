#!/usr/bin/env bash
# `rayonet import --encoder-init` on a torchvision-layout ResNet state dict that PyTorch wrote
# (tests/fixtures/torch/resnet_tiny_fp16.pth: ResNet-18's names at the tiny config's widths, in
# fp16), then the C++ side loads the result as the encoder init. Needs no torch.
# Usage: test_converter.sh SOURCE_DIR RAYONET_BINARY TEST_BINARY
set -euo pipefail
src="$1"
rayonet="$2"
tests="$3"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fixtures="$src/tests/fixtures/torch"
"$rayonet" import --encoder-init --config "$src/configs/ci-tiny.json" "$fixtures/resnet_tiny_fp16.pth" \
  -o "$tmp/encoder.safetensors"
# A torchvision ResNet is recognised by its names, without --encoder-init.
"$rayonet" import --config "$src/configs/ci-tiny.json" "$fixtures/resnet_tiny_fp16.pth" -o "$tmp/auto.safetensors" |
  grep -q "encoder init"
# The import refuses what is not a ResNet state dict, and a ResNet of other widths.
if "$rayonet" import --encoder-init "$fixtures/tiny_occnet.pt" -o "$tmp/bad.safetensors" 2>/dev/null; then
  echo "import --encoder-init accepted a state dict that is not a torchvision ResNet"; exit 1
fi
if "$rayonet" import --encoder-init "$fixtures/resnet_tiny_fp16.pth" -o "$tmp/bad.safetensors" 2>/dev/null; then
  echo "import --encoder-init accepted a ResNet whose widths are not the default config's"; exit 1
fi
RAYONET_ENCODER_INIT="$tmp/encoder.safetensors" "$tests" --gtest_filter='EncoderInit.*' --gtest_also_run_disabled_tests

#!/usr/bin/env python3
"""Convert a torchvision ResNet-18 state dict (.pth) into rayonet's encoder tensors.

    python3 tools/convert_torchvision_resnet18.py resnet18-f37072fd.pth resnet18_encoder.safetensors
    rayonet train --init-encoder resnet18_encoder.safetensors ...

torchvision's keys (conv1.weight, bn1.running_mean, layer1.0.conv1.weight, ...) become
encoder.features.<key>; the 1000-class fc is dropped (rayonet's encoder.fc is 512 -> 256 and
is trained from scratch). Needs torch and safetensors (pip install torch safetensors).
"""
import argparse
import sys

EXPECTED_BLOCKS = {"layer1": 2, "layer2": 2, "layer3": 2, "layer4": 2}


def convert(state_dict):
    out = {}
    for key, value in state_dict.items():
        if key.startswith("fc."):
            continue
        head = key.split(".")[0]
        if head not in ("conv1", "bn1") and head not in EXPECTED_BLOCKS:
            raise ValueError(f"unexpected key {key!r}: not a torchvision ResNet-18 state dict")
        out["encoder.features." + key] = value.detach().contiguous()
    for layer, blocks in EXPECTED_BLOCKS.items():
        for b in range(blocks):
            if f"encoder.features.{layer}.{b}.conv1.weight" not in out:
                raise ValueError(f"missing {layer}.{b}: not a ResNet-18 state dict")
    if "encoder.features.conv1.weight" not in out or tuple(out["encoder.features.conv1.weight"].shape[1:]) != (3, 7, 7):
        raise ValueError("conv1.weight is missing or not 7x7 over RGB")
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("input", help="torchvision ResNet-18 state dict (.pth)")
    parser.add_argument("output", help="safetensors file with encoder.features.* tensors")
    args = parser.parse_args(argv)
    import torch
    from safetensors.torch import save_file

    state = torch.load(args.input, map_location="cpu", weights_only=True)
    if isinstance(state, dict) and "state_dict" in state:
        state = state["state_dict"]
    try:
        tensors = convert(state)
    except ValueError as e:
        print(f"convert_torchvision_resnet18: {args.input}: {e}", file=sys.stderr)
        return 1
    tensors = {k: (v if v.dtype == torch.int64 else v.float()) for k, v in tensors.items()}
    save_file(tensors, args.output, metadata={"source": "torchvision resnet18", "converter": "rayonet"})
    print(f"wrote {len(tensors)} tensors to {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Writes tests/fixtures/tiny_model_parity.safetensors: a tiny Ray-ONet (Config.tiny()) with
every tensor randomised (zero-initialised layers too, so every path carries signal), its
inputs, and the reference outputs and gradients computed in float64 by rayonet_reference.py.

    python3 -m venv venv && venv/bin/pip install torch safetensors numpy
    venv/bin/python tests/reference/make_fixtures.py [--weights CHECKPOINT.safetensors]

With --weights, the tiny fixture starts from a rayonet checkpoint of the tiny config (its
state_dict; "optimizer.*" tensors are ignored) instead of random weights, so the reference
runs exactly the weights rayonet saved.

CI needs no PyTorch: the fixture file is committed and replayed by tests/model/.
"""
import argparse
import dataclasses
import json
import pathlib

import torch
from safetensors.torch import load_file, save_file

from rayonet_reference import Config, RayONet, ray_loss, sample_local

OUT = pathlib.Path(__file__).resolve().parents[1] / "fixtures" / "tiny_model_parity.safetensors"
OUT_FULL = pathlib.Path(__file__).resolve().parents[1] / "fixtures" / "full_model_forward.safetensors"


def fnv1a64(text):
    h = 1469598103934665603
    for c in text.encode():
        h ^= c
        h = (h * 1099511628211) % (1 << 64)
    return h


def formula_weights(model):
    """Weights from a formula that tests/model/test_rayonet.cpp computes the same way, so the
    full-size network (14 M parameters) can be checked without shipping its weights:
    value[i] = amplitude * sin(0.7 * i + phase), phase = (fnv1a64(name) % 1000) / 100,
    amplitude = 1 / sqrt(fan_in) (0.5 for vectors); running_var = 1 + 0.5 * sin(...)^2."""
    with torch.no_grad():
        for name, t in model.state_dict().items():
            if name.endswith("num_batches_tracked"):
                t.fill_(0)
                continue
            i = torch.arange(t.numel(), dtype=torch.float64)
            wave = torch.sin(0.7 * i + (fnv1a64(name) % 1000) / 100.0)
            if name.endswith("running_var"):
                values = 1.0 + 0.5 * wave * wave
            else:
                amplitude = t[0].numel() ** -0.5 if t.dim() > 1 else 0.5
                values = amplitude * wave
            t.copy_(values.reshape(t.shape).to(t.dtype))


def full_forward_fixture():
    """Eval-mode forward of the default (full-width) network at 224x224 on formula weights."""
    torch.manual_seed(7)
    cfg = Config()
    model = RayONet(cfg)
    formula_weights(model)
    model = model.double().eval()
    image = torch.rand(1, 3, cfg.image_size, cfg.image_size).float()
    p = torch.rand(1, 32, 2).float()
    s = torch.tensor([1.5]).float()
    with torch.no_grad():
        z, local = model.encoder(image.double())
        logits = model(image.double(), p.double(), s.double())
    tensors = {"in.image": image, "in.p": p, "in.s": s, "out.eval.z": z.float(),
               "out.eval.local_sampled": sample_local(local, p.double()).float(), "out.eval.logits": logits.float()}
    metadata = {"config": json.dumps(dataclasses.asdict(cfg)), "generator": "tests/reference/make_fixtures.py",
                "weights": "formula_weights", "torch_version": torch.__version__}
    save_file({k: v.contiguous() for k, v in tensors.items()}, str(OUT_FULL), metadata=metadata)
    print(f"wrote {OUT_FULL} ({OUT_FULL.stat().st_size} bytes)")


def load_rayonet_checkpoint(model, path):
    state = {k: v for k, v in load_file(path).items() if not k.startswith("optimizer.")}
    model.load_state_dict({k: v.to(torch.int64) if k.endswith("num_batches_tracked") else v.float()
                           for k, v in state.items()}, strict=True)


def main(weights=None, out_path=OUT):
    torch.manual_seed(20261213)
    cfg = Config.tiny()
    model = RayONet(cfg)
    if weights:
        load_rayonet_checkpoint(model, weights)
    with torch.no_grad():
        for name, t in ([] if weights else model.state_dict().items()):
            if name.endswith("num_batches_tracked"):
                t.fill_(3)
            elif name.endswith("running_var"):
                t.uniform_(0.5, 1.5)
            elif name.endswith("running_mean"):
                t.uniform_(-0.2, 0.2)
            elif name.endswith(".weight") and ".bn" in name.replace("downsample.1", ".bn"):
                t.uniform_(0.5, 1.5)  # BatchNorm2d gamma
            else:
                fan_in = t[0].numel() if t.dim() > 1 else 4
                t.uniform_(-1.0, 1.0).mul_(fan_in ** -0.5)
    # Round to float32 first so both sides start from identical values, then compute in float64.
    initial = {k: (v.clone() if v.dtype == torch.int64 else v.float().clone()) for k, v in model.state_dict().items()}
    model = model.double()

    B, T = 2, 16
    image = torch.rand(B, 3, cfg.image_size, cfg.image_size).float()
    p = torch.rand(B, T, 2).float()
    p[0, 0] = torch.tensor([0.0, 0.0])  # corners and edges exercise border padding
    p[0, 1] = torch.tensor([1.0, 1.0])
    p[1, 0] = torch.tensor([1.0, 0.25])
    s = torch.tensor([1.2, 1.8]).float()
    occupancy = (torch.rand(B, T, cfg.samples) > 0.6).float()

    out = {}
    # Eval mode from the initial state.
    model.eval()
    with torch.no_grad():
        z, local = model.encoder(image.double())
        out["out.eval.z"] = z
        out["out.eval.local"] = local
        out["out.eval.local_sampled"] = sample_local(local, p.double())
        out["out.eval.logits"] = model(image.double(), p.double(), s.double())
    # Train mode: batch statistics, one running-statistics update, loss and gradients. The
    # intermediates and their gradients let the encoder and the decoder be tested on their own.
    model.train()
    z, local = model.encoder(image.double())
    local.retain_grad()
    local_sampled = sample_local(local, p.double())
    local_sampled.retain_grad()
    z.retain_grad()
    logits = model.decoder(p.double(), local_sampled, z, s.double())
    logits.retain_grad()
    loss = ray_loss(logits, occupancy.double())
    loss.backward()
    out["out.train.z"] = z.detach()
    out["out.train.local"] = local.detach()
    out["out.train.local_sampled"] = local_sampled.detach()
    out["out.train.logits"] = logits.detach()
    out["out.train.loss"] = loss.detach().reshape(1)
    out["grad.out.z"] = z.grad
    out["grad.out.local"] = local.grad
    out["grad.out.local_sampled"] = local_sampled.grad
    out["grad.out.logits"] = logits.grad
    for name, param in model.named_parameters():
        out["grad." + name] = param.grad
    for name, buf in model.named_buffers():
        out["running." + name] = buf

    tensors = {"param." + k: v.contiguous() for k, v in initial.items()}
    tensors["in.image"] = image
    tensors["in.p"] = p
    tensors["in.s"] = s
    tensors["in.occupancy"] = occupancy
    for k, v in out.items():
        v = v.detach()
        tensors[k] = (v if v.dtype == torch.int64 else v.float()).contiguous()
    metadata = {
        "config": json.dumps(dataclasses.asdict(cfg)),
        "generator": "tests/reference/make_fixtures.py",
        "torch_version": torch.__version__,
        "batch": str(B),
        "rays_per_image": str(T),
    }
    out_path = pathlib.Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    save_file(tensors, str(out_path), metadata=metadata)
    print(f"wrote {out_path} ({out_path.stat().st_size} bytes, {len(tensors)} tensors), train loss {loss.item():.6f}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Write rayonet's parity fixtures from the PyTorch reference.")
    parser.add_argument("--weights", help="start the tiny fixture from this rayonet checkpoint (tiny config)")
    parser.add_argument("--out", default=str(OUT), help="where to write the tiny fixture")
    args = parser.parse_args()
    main(args.weights, args.out)
    if not args.weights:
        full_forward_fixture()

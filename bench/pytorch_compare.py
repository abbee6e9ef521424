#!/usr/bin/env python3
"""rayonet next to PyTorch (and ONNX Runtime, OpenVINO) on the CPU or a CUDA GPU: the same cases, inputs and weights.

    /work/venv-torch/bin/python bench/pytorch_compare.py [--rayonet ./build/bin/rayonet|none]
        [--device cpu|cuda] [--model CKPT.safetensors] [--image examples/images/chair.png] [--pairs N] [--repeats R]
        [--warmup W] [--cases forward,train8,train64] [--configs same,same+compile,...]
        [--chunks 1024,4096,16384] [--peers onnxruntime,openvino] [--threads T] [--json OUT]

Cases (as `rayonet bench model`, see bench/bench_model.hpp):
  forward  eval forward of one image at S = 128: the encoder once, then the decoder over the
           16384 rays (128 samples each), sigmoid included; no marching cubes. rayonet runs it
           with its zero skipping ("forward") and without ("forward_dense"), both timed.
  trainB   one training step at B images x 1024 rays: train-mode forward, BCE on logits
           (summed over samples, averaged over rays), backward, Adam (lr 1e-4).
The forward's input is a real image, --image (default the bundled examples/images/chair.png),
which both sides read the same way: rayonet with `bench model --image`, this script as
core/io/image's read_image does (8-bit RGB to [0, 1], bilinear enlargement with pixel-centre
alignment to the encoder's size). The training inputs are synthetic (random images, uv in
[0, 1], 0/1 occupancies: a training step's time does not depend on the image).

Weights: --model (default the bundled models/rayonet-demo.safetensors), loaded into the
reference with strict names on every peer; rayonet loads the same file.

PyTorch configurations, "+"-joined: an algorithm, then options.
  reference  tests/reference/rayonet_reference.py as it is: the forward builds conv_local's
             512-channel input at S/2, training runs conv_local on the full map of each image;
             Conv1d decoder; torch.optim.Adam's default (foreach) step
  same       rayonet's algorithms (bench/same_algorithms.py): the forward projects each source
             map before upsampling and runs the decoder as Linear layers with the eval CBNs
             folded in; training samples the source maps at the rays, Linear decoder with
             batch statistics, fused Adam (foreach where this torch has no fused CPU Adam)
  +channels_last  encoder weights and image in channels_last
  +compile        torch.compile (inductor) of the encoder and decoder, or of the training forward
  +freezing       torch.compile with inductor's freezing (options={"freezing": True}): weights
                  as constants; forward only, under torch.no_grad()
  +max-autotune   torch.compile(mode="max-autotune")
  +cudnn_benchmark  CUDA only: torch.backends.cudnn.benchmark = True for this configuration
                  (cuDNN times its convolution algorithms on the first calls, the check and
                  the warm-up, and keeps the fastest); off for every other configuration
The forward runs every configuration at each --chunks size (rays per decoder call; rayonet's
is ReconstructOptions::ray_batch, 4096). Eager forwards run under torch.inference_mode(),
compiled ones under torch.no_grad(). Before any timing each configuration's output is checked
against the plain reference on the same input (forward: the probabilities; training: the
logits and every parameter's gradient), the max abs difference printed, and a configuration
over --tolerance is an error: a fast wrong variant cannot win.

--device cuda: the model, its parameters and every input on the GPU (the inputs drawn as on
the CPU, then moved: both devices see the same values), each timed region starting and ending
with torch.cuda.synchronize() (launches are asynchronous), fp32 throughout as rayonet (TF32 off
for cuDNN and matmul). The default configurations there are reference, reference+cudnn_benchmark,
same, same+channels_last, same+compile and same+cudnn_benchmark; the ONNX peers run on the CPU
only and are skipped. rayonet picks its device itself (its --device or $RAYONET_DEVICE).
--rayonet none: PyTorch alone (no rayonet subprocess, no ratios), e.g. where rayonet does not
run on the machine.

--peers onnxruntime,openvino: the forward of "same" exported to ONNX (two graphs: the encoder
with the folding, and one decoder chunk; opset 17), run in ONNX Runtime (all graph
optimisations) and OpenVINO (CPU, latency hint), outputs checked against PyTorch's.

Timing is interleaved: each of --pairs rounds runs `rayonet bench model --json` (a
subprocess), then every peer configuration, never two at once (each uses every core).
Reported per case: medians over the rounds, and the ratio rayonet / best peer taken per round
(below 1: rayonet is faster). Each round's time of a configuration is itself the median of
--repeats calls after --warmup. rayonet's share of skipped multiply-adds (`--skip-stats`) is
measured once on these weights and once at rayonet's random initialisation, on the same image.

The JSON (default: bench/results/<UTC date and time>-<machine>.json) holds every measurement,
the machine (lscpu's model name; on CUDA the GPU's name, the CUDA and cuDNN versions), the device,
the load average before and after, the commit, the versions
and the command line.
"""
import argparse
import dataclasses
import datetime
import gc
import json
import os
import pathlib
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import traceback

import torch
import torch.nn.functional as F

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "reference"))
sys.path.insert(0, str(ROOT / "bench"))
from rayonet_reference import Config, RayONet, ray_loss, sample_local  # noqa: E402
from same_algorithms import SameForward, SameTrain  # noqa: E402

FORWARD_CONFIGS = ["reference", "reference+compile", "same", "same+channels_last", "same+compile",
                   "same+compile+freezing", "same+max-autotune"]
TRAIN_CONFIGS = ["reference", "reference+compile", "same", "same+channels_last", "same+compile"]
CUDA_CONFIGS = ["reference", "reference+cudnn_benchmark", "same", "same+channels_last", "same+compile",
                "same+cudnn_benchmark"]  # forward and training alike
OPTIONS = {"channels_last", "compile", "freezing", "max-autotune", "cudnn_benchmark"}
PEERS = ["onnxruntime", "openvino"]


class Skipped(Exception):
    pass


class WrongResult(Exception):
    pass


# ---- the network, its weights and inputs ----
def checkpoint_config(path):
    from safetensors import safe_open
    with safe_open(path, framework="pt") as f:
        meta = f.metadata() or {}
    cfg = Config()
    if "config" in meta:
        known = {f.name for f in dataclasses.fields(Config)}
        values = {k: v for k, v in json.loads(meta["config"]).items() if k in known}
        cfg = Config(**{**dataclasses.asdict(cfg), **values})
    return cfg


def load_state(path):
    from safetensors.torch import load_file
    state = {k: v for k, v in load_file(path).items() if not k.startswith("optimizer.")}
    return {k: v.to(torch.int64) if k.endswith("num_batches_tracked") else v.float() for k, v in state.items()}


def build_model(cfg, state, device="cpu"):
    """The reference network with the checkpoint's tensors, strict names (every name on both
    sides), on device."""
    model = RayONet(cfg)
    result = model.load_state_dict(state, strict=True)
    assert not result.missing_keys and not result.unexpected_keys, result
    return model.to(device)


def read_image(path, size):
    """As core/io/image's read_image(path, size): RGB in [0, 1], alpha composited onto white,
    resized to size x size (bilinear, pixel-centre alignment, as OpenCV's INTER_LINEAR when
    enlarging). [1, 3, size, size]."""
    import numpy as np
    from PIL import Image
    with Image.open(path) as im:
        if im.mode not in ("RGB", "RGBA", "L", "LA"):
            raise ValueError(f"{path}: mode {im.mode}: only 8-bit grey or RGB images are read here")
        rgba = np.asarray(im.convert("RGBA"), dtype=np.float32) / 255.0
    rgb = rgba[..., :3] * rgba[..., 3:] + (1.0 - rgba[..., 3:])
    x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).unsqueeze(0)
    if x.shape[-2:] == (size, size):
        return x
    if x.shape[-1] > size or x.shape[-2] > size:
        raise ValueError(f"{path}: {x.shape[-1]} x {x.shape[-2]} is larger than {size}: rayonet shrinks by pixel "
                         "area, which this script does not reproduce; give an image at most the encoder's size")
    return F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False)


def frustum_rays(S):
    """The S x S rays of core/inference/reconstruct.cpp: ray v * S + u at ((u, v) / (S - 1))."""
    ray = torch.arange(S * S)
    return torch.stack([(ray % S).float() / (S - 1), (ray // S).float() / (S - 1)], dim=1)


# ---- timing ----
def synchronize(device):
    if device == "cuda":
        torch.cuda.synchronize()


def time_median(fn, warmup, repeats, device="cpu"):
    for _ in range(warmup):
        fn()
    ms = []
    for _ in range(max(1, repeats)):
        synchronize(device)  # nothing queued before the region runs inside it
        t0 = time.perf_counter()
        fn()
        synchronize(device)  # everything the region queued has run
        ms.append(1000.0 * (time.perf_counter() - t0))
    ms.sort()
    med = ms[len(ms) // 2]  # the same median as bench/harness.cpp
    return med, (ms[-1] - ms[0]) / med if med > 0 else 0.0


def parse_config(name):
    algorithm, *options = name.split("+")
    if algorithm not in ("reference", "same") or not set(options) <= OPTIONS:
        raise ValueError(f"unknown configuration {name!r}: reference or same, then +{', +'.join(sorted(OPTIONS))}")
    return algorithm, set(options)


def cudnn_mode(options):
    """cuDNN's benchmark mode on for a +cudnn_benchmark configuration, off for every other one:
    set before its check and before each of its timed rounds (the setting is global)."""
    torch.backends.cudnn.benchmark = "cudnn_benchmark" in options


def compiler(options):
    """torch.compile with the options' settings. Each setting must be the compile call's own
    (mode, options), not a global one: dynamo reuses a graph compiled for an equal backend,
    so a second model of the same class would run the first one's graph."""
    if "max-autotune" in options:
        return lambda f: torch.compile(f, mode="max-autotune")
    if "freezing" in options:
        return lambda f: torch.compile(f, options={"freezing": True})
    if "compile" in options:
        return torch.compile
    return lambda f: f


def adam(params, fused):
    if fused:
        try:
            return torch.optim.Adam(params, lr=1e-4, fused=True), "fused"
        except (RuntimeError, TypeError):
            pass
    return torch.optim.Adam(params, lr=1e-4, foreach=True), "foreach"


# ---- forward: one image at S = 128, as core/inference/reconstruct.cpp ----
def forward_runner(model, algorithm, options, image, p_all, s, chunk):
    """run() -> probabilities [S * S, samples] of one image, the decoder in chunk-ray calls."""
    model = model.eval()
    img = image
    if "channels_last" in options:
        model.encoder.to(memory_format=torch.channels_last)
        img = image.contiguous(memory_format=torch.channels_last)
    wrap = compiler(options)
    grad_ctx = torch.no_grad if options & {"compile", "freezing", "max-autotune"} else torch.inference_mode
    R = p_all.shape[0]
    if algorithm == "reference":
        encoder, decoder = wrap(model.encoder), wrap(model.decoder)

        def run():
            with grad_ctx():
                z, local = encoder(img)
                out = []
                for b in range(0, R, chunk):
                    p = p_all[b:b + chunk].unsqueeze(0)
                    out.append(torch.sigmoid(decoder(p, sample_local(local, p), z, s))[0])
                return torch.cat(out)
    else:
        same = SameForward(model)
        encode, decode = wrap(same.encode), wrap(same.decode)

        def run():
            with grad_ctx():
                local, folded = encode(img, s)
                return torch.cat([decode(local, p_all[b:b + chunk], folded) for b in range(0, R, chunk)])
    return run


def forward_rows(cfg, state, args, image):
    sh = shapes(args)
    dev = args.device
    p_all, s = frustum_rays(sh["S"]).to(dev), torch.tensor([cfg.default_scale]).to(dev)
    cudnn_mode(set())
    with torch.inference_mode():
        expected = forward_runner(build_model(cfg, state, dev), "reference", set(), image, p_all, s, 4096)()
    runners = []
    for config in args.forward_configs:
        algorithm, options = parse_config(config)
        for chunk in args.chunks:
            name = f"{config}/{chunk}-ray chunks"
            runners.append(prepare(name, "forward", args, lambda: forward_check(
                forward_runner(build_model(cfg, state, dev), algorithm, options, image, p_all, s, chunk),
                expected, args.tolerance), options))
    for peer in args.peers:
        for chunk in args.chunks:
            runners.append(prepare(f"{peer}/{chunk}-ray chunks", "forward", args, lambda: forward_check(
                export_runner(peer, build_model(cfg, state), image, p_all, s, chunk, args), expected,
                args.tolerance)))
    return runners


def forward_check(run, expected, tolerance):
    got = run()  # compiles, when compiled (freezing needs it under torch.no_grad(), as run() is)
    diff = (got - expected).abs().max().item()
    if not diff <= tolerance:
        raise WrongResult(f"probabilities differ from the reference by {diff:.3g} (tolerance {tolerance:g})")
    return run, {"max_abs_diff": diff}


# ---- the ONNX peers: "same"'s forward exported, two graphs ----
class EncodeGraph(torch.nn.Module):
    def __init__(self, same):
        super().__init__()
        self.same = same

    def forward(self, image, s):
        local, folded = self.same.encode(image, s)
        return (local, *folded)


class DecodeGraph(torch.nn.Module):
    def __init__(self, same):
        super().__init__()
        self.same = same

    def forward(self, local, p, *folded):
        return self.same.decode(local, p, list(folded))


def export_runner(peer, model, image, p_all, s, chunk, args):
    import numpy as np
    same = SameForward(model.eval())
    folder = pathlib.Path(args.onnx_dir)
    folder.mkdir(parents=True, exist_ok=True)
    enc_path, dec_path = folder / "encode.onnx", folder / f"decode-{chunk}.onnx"
    with torch.no_grad():
        local, *folded = EncodeGraph(same)(image, s)
        n = len(folded)
        if not enc_path.exists():
            torch.onnx.export(EncodeGraph(same), (image, s), str(enc_path), opset_version=17, dynamo=False,
                              input_names=["image", "s"], output_names=["local"] + [f"f{i}" for i in range(n)])
        if not dec_path.exists():
            torch.onnx.export(DecodeGraph(same), (local, p_all[:chunk], *folded), str(dec_path), opset_version=17,
                              dynamo=False, input_names=["local", "p"] + [f"f{i}" for i in range(n)],
                              output_names=["probabilities"])
    img, s_np = image.numpy(), s.numpy()
    chunks = [np.ascontiguousarray(p_all[b:b + chunk].numpy()) for b in range(0, p_all.shape[0], chunk)]
    names = ["local"] + [f"f{i}" for i in range(n)]
    if peer == "onnxruntime":
        import onnxruntime as ort
        so = ort.SessionOptions()
        so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        so.intra_op_num_threads = args.threads
        enc = ort.InferenceSession(str(enc_path), so, providers=["CPUExecutionProvider"])
        dec = ort.InferenceSession(str(dec_path), so, providers=["CPUExecutionProvider"])

        def run():
            e = enc.run(None, {"image": img, "s": s_np})
            feeds = dict(zip(names, e))
            return torch.from_numpy(np.concatenate([dec.run(None, {**feeds, "p": p})[0] for p in chunks]))
    else:
        import openvino as ov
        core = ov.Core()
        # f32: on a CPU with bf16 units OpenVINO would otherwise compute in bf16.
        config = {"PERFORMANCE_HINT": "LATENCY", "INFERENCE_NUM_THREADS": args.threads, "INFERENCE_PRECISION_HINT": "f32"}
        enc = core.compile_model(core.read_model(str(enc_path)), "CPU", config)
        dec = core.compile_model(core.read_model(str(dec_path)), "CPU", config)
        enc_req, dec_req = enc.create_infer_request(), dec.create_infer_request()

        def run():
            e = enc_req.infer({"image": img, "s": s_np})
            feeds = {name: e[enc.output(i)] for i, name in enumerate(names)}
            out = []
            for p in chunks:
                r = dec_req.infer({**feeds, "p": p})
                out.append(np.array(r[dec.output(0)]))
            return torch.from_numpy(np.concatenate(out))
    return run


# ---- training step at B images x 1024 rays ----
def train_inputs(cfg, args, batch):
    sh = shapes(args)
    gen = torch.Generator().manual_seed(args.seed + batch)
    T, size, M = sh["rays"], cfg.image_size, cfg.samples
    inputs = (torch.rand(batch, 3, size, size, generator=gen), torch.rand(batch, T, 2, generator=gen),
              torch.full((batch,), cfg.default_scale), (torch.rand(batch, T, M, generator=gen) > 0.5).float())
    return tuple(x.to(args.device) for x in inputs)  # drawn on the CPU: the same values on every device


def train_runner(model, algorithm, options, inputs):
    """(step, check): step() is one training step; check() the logits and gradients of one
    forward and backward, without the optimizer."""
    image, p, s, occ = inputs
    model = model.train()
    img = image
    if "channels_last" in options:
        model.encoder.to(memory_format=torch.channels_last)
        img = image.contiguous(memory_format=torch.channels_last)
    opt, kind = adam(model.parameters(), fused=algorithm == "same")
    net = compiler(options)(model if algorithm == "reference" else SameTrain(model))

    def step():
        opt.zero_grad(set_to_none=True)
        loss = ray_loss(net(img, p, s), occ)
        loss.backward()
        opt.step()

    def check():
        opt.zero_grad(set_to_none=True)
        logits = net(img, p, s)
        ray_loss(logits, occ).backward()
        grads = [t.grad.detach().clone() for t in model.parameters()]
        opt.zero_grad(set_to_none=True)
        return logits.detach(), grads

    return step, check, kind


def train_rows(cfg, state, args, batch):
    inputs = train_inputs(cfg, args, batch)
    cudnn_mode(set())
    _, ref_check, _ = train_runner(build_model(cfg, state, args.device), "reference", set(), inputs)
    ref_logits, ref_grads = ref_check()
    grad_scale = max(g.abs().max().item() for g in ref_grads)
    logit_scale = max(1.0, ref_logits.abs().max().item())

    def checked(config):
        algorithm, options = parse_config(config)
        if "freezing" in options:
            raise Skipped("freezing is for inference (weights as constants)")
        step, check, kind = train_runner(build_model(cfg, state, args.device), algorithm, options, inputs)
        logits, grads = check()  # compiles, when compiled
        d_logits = (logits - ref_logits).abs().max().item()
        d_grads = max((a - b).abs().max().item() for a, b in zip(grads, ref_grads))
        info = {"max_abs_diff_logits": d_logits, "max_abs_diff_grads": d_grads, "grad_scale": grad_scale,
                "adam": kind}
        if not (d_logits <= args.tolerance_train * logit_scale and d_grads <= args.tolerance_train * grad_scale):
            raise WrongResult(f"logits differ by {d_logits:.3g} (scale {logit_scale:.3g}), gradients by "
                              f"{d_grads:.3g} (scale {grad_scale:.3g}); tolerance {args.tolerance_train:g} x scale")
        return step, info

    return [prepare(config, f"train{batch}", args, lambda config=config: checked(config), parse_config(config)[1])
            for config in args.train_configs]


# ---- running the peers ----
def prepare(name, case, args, build, options=frozenset()):
    """A row: build() -> (run, info) compiles and checks; a configuration that fails is
    reported and not timed, and one whose result is wrong also fails the script at the end.
    options: the configuration's, for the global settings its check and rounds run under."""
    t0 = time.perf_counter()
    row = {"case": case, "config": name, "options": sorted(options)}
    try:
        cudnn_mode(options)
        run, info = build()
        row.update(info)
        row["run"] = run
        row["setup_s"] = round(time.perf_counter() - t0, 1)
        diffs = ", ".join(f"{k} {v:.2g}" for k, v in info.items() if k.startswith("max_abs"))
        print(f"  ready   {case:8s} {name:40s} setup {row['setup_s']:6.1f} s, {diffs}", file=sys.stderr, flush=True)
    except WrongResult as e:
        row["wrong"] = str(e)
        print(f"  WRONG   {case:8s} {name:40s} {e}", file=sys.stderr, flush=True)
    except Exception as e:  # a configuration that does not work here is reported, not fatal
        row["skipped"] = reason(e)
        print(f"  skipped {case:8s} {name:40s} {row['skipped']}", file=sys.stderr, flush=True)
    gc.collect()
    return row


def reason(e):
    text = f"{type(e).__name__}: {e}".strip().splitlines()
    return text[0][:300] if text else type(e).__name__


def shapes(args):
    return {"S": 16 if args.quick else 128, "rays": 64 if args.quick else 1024}


def rayonet_call(args, cases, extra=(), model=True):
    cmd = [args.rayonet, "bench", "model", "--json", "--cases", ",".join(cases), "--seed", str(args.seed),
           "--image", args.image, *extra]
    if model:
        cmd += ["--model", args.model]
    if args.quick:
        cmd += ["--quick"]
    print("  " + " ".join(cmd), file=sys.stderr, flush=True)
    return json.loads(subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True).stdout)


def rayonet_cases(args):
    return [c for case in args.cases for c in (["forward", "forward_dense"] if case == "forward" else [case])]


# ---- the record ----
def machine():
    try:
        out = subprocess.run(["lscpu"], stdout=subprocess.PIPE, text=True, check=True).stdout
        model = next((line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name")), "")
    except (OSError, subprocess.CalledProcessError):
        model = ""
    return model or "unknown CPU"


def commit():
    def git(*a):
        return subprocess.run(["git", "-C", str(ROOT), *a], stdout=subprocess.PIPE, text=True).stdout.strip()
    head = git("rev-parse", "--short", "HEAD")
    return head + ("-dirty" if git("status", "--porcelain", "--untracked-files=no") else "")


def versions():
    out = {"torch": torch.__version__}
    for name in ("onnxruntime", "openvino", "onnx"):
        try:
            out[name] = __import__(name).__version__
        except ImportError:
            out[name] = None
    return out


def summarise(args, rounds, rows):
    """Per case: rayonet's median, each peer's, the best peer (lowest median), and the ratio
    rayonet / best peer per round (the same round's two times); with --rayonet none the peers only."""
    summary = []
    for case in args.cases:
        peers = {r["config"]: [x[case][r["config"]] for x in rounds["peers"]] for r in rows
                 if r["case"] == case and "run" in r}
        if not peers:
            continue
        best = min(peers, key=lambda c: statistics.median(peers[c]))
        if args.rayonet is None:
            summary.append({"case": case, "rayonet_case": None, "rayonet_ms": None, "best_peer": best,
                            "best_peer_ms": statistics.median(peers[best]), "ratio": None,
                            "peers_ms": {c: statistics.median(v) for c, v in peers.items()}})
            continue
        for ours in (["forward", "forward_dense"] if case == "forward" else [case]):
            mine = [x[ours] for x in rounds["rayonet"]]
            ratios = [a / b for a, b in zip(mine, peers[best])]
            summary.append({"case": case, "rayonet_case": ours, "rayonet_ms": statistics.median(mine),
                            "best_peer": best, "best_peer_ms": statistics.median(peers[best]),
                            "ratio": statistics.median(ratios), "ratio_min": min(ratios), "ratio_max": max(ratios),
                            "peers_ms": {c: statistics.median(v) for c, v in peers.items()}})
    return summary


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rayonet", default=str(ROOT / "build" / "bin" / "rayonet"),
                    help="the rayonet binary ('none': PyTorch alone)")
    ap.add_argument("--device", choices=["cpu", "cuda"], default="cpu", help="where PyTorch runs")
    ap.add_argument("--model", default=str(ROOT / "models" / "rayonet-demo.safetensors"),
                    help="a rayonet checkpoint (.safetensors): every side runs its weights")
    ap.add_argument("--image", default=str(ROOT / "examples" / "images" / "chair.png"), help="the forward's input")
    ap.add_argument("--pairs", type=int, default=5, help="rounds of rayonet then the peers (medians over them)")
    ap.add_argument("--repeats", type=int, default=5, help="timed calls per round, case and configuration (median)")
    ap.add_argument("--warmup", type=int, default=1, help="untimed calls first, each round")
    ap.add_argument("--cases", default="forward,train8,train64")
    ap.add_argument("--configs", help="PyTorch configurations for every case (default: per case and device, "
                    "see above)")
    ap.add_argument("--chunks", default="1024,4096,16384", help="forward: rays per decoder call")
    ap.add_argument("--peers", default="", help="forward: onnxruntime,openvino")
    ap.add_argument("--threads", type=int, default=os.cpu_count(), help="threads of every peer (default: all cores)")
    ap.add_argument("--tolerance", type=float, default=1e-4, help="forward: max abs difference of probabilities")
    ap.add_argument("--tolerance-train", type=float, default=1e-3,
                    help="training: max abs difference of logits and gradients, relative to their largest magnitude")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="S = 16, 64 rays (with a tiny checkpoint: a smoke test)")
    ap.add_argument("--note", default="conditions not given",
                    help="the conditions (what else ran, the commit), recorded in the JSON")
    ap.add_argument("--json", dest="json_out", help="default: bench/results/<date>-<machine>.json")
    args = ap.parse_args()
    args.cases = [c for c in args.cases.split(",") if c]
    for c in args.cases:
        if c != "forward" and not (c.startswith("train") and c[5:].isdigit() and int(c[5:]) > 0):
            ap.error(f"unknown case {c!r}: forward or train<B>")
    if args.device == "cuda" and not torch.cuda.is_available():
        ap.error(f"--device cuda: torch {torch.__version__} (CUDA {torch.version.cuda or 'not built in'}) "
                 "sees no CUDA device")
    chosen = [c for c in args.configs.split(",") if c] if args.configs else None
    if chosen is None and args.device == "cuda":
        chosen = CUDA_CONFIGS
    args.forward_configs = chosen if chosen is not None else FORWARD_CONFIGS
    args.train_configs = chosen if chosen is not None else TRAIN_CONFIGS
    for c in set(args.forward_configs) | set(args.train_configs):
        try:
            _, options = parse_config(c)
        except ValueError as e:
            ap.error(str(e))
        if "cudnn_benchmark" in options and args.device != "cuda":
            ap.error(f"{c}: +cudnn_benchmark is cuDNN's benchmark mode, CUDA only: it needs --device cuda")
    if args.rayonet == "none":
        args.rayonet = None
    args.chunks = [int(c) for c in args.chunks.split(",") if c]
    args.peers = [p for p in args.peers.split(",") if p]
    for p in args.peers:
        if p not in PEERS:
            ap.error(f"unknown peer {p!r}: {', '.join(PEERS)}")
    peers_skipped = []
    if args.device == "cuda" and args.peers:
        peers_skipped, args.peers = args.peers, []
        print(f"--peers {','.join(peers_skipped)}: skipped with --device cuda (the ONNX peers run on the CPU only "
              "here)", file=sys.stderr)
    started = datetime.datetime.now(datetime.timezone.utc)
    cpu = machine()
    gpu = torch.cuda.get_device_name() if args.device == "cuda" else None
    cuda_version = torch.version.cuda if args.device == "cuda" else None
    cudnn_version = torch.backends.cudnn.version() if args.device == "cuda" else None
    if not args.json_out:
        if gpu:
            slug = re.sub(r"[^a-z0-9]+", "-", gpu.lower()).strip("-")
        else:
            slug = re.sub(r"[^a-z0-9]+", "-", cpu.lower()).strip("-") + f"-{os.cpu_count()}cpu"
        args.json_out = str(ROOT / "bench" / "results" / f"{started:%Y-%m-%dT%H%MZ}-{slug}.json")
    args.onnx_dir = tempfile.mkdtemp(prefix="rayonet-onnx-")  # the exported graphs, removed at the end
    load_before = os.getloadavg()

    torch.set_num_threads(args.threads)
    torch._dynamo.config.cache_size_limit = 256  # every configuration's graphs kept, none evicted to eager
    if args.device == "cuda":  # fp32 as rayonet: no TF32 in cuDNN's convolutions or in matmul
        torch.backends.cudnn.allow_tf32 = False
        torch.backends.cuda.matmul.allow_tf32 = False
    on = (f"{gpu} (CUDA {cuda_version}, cuDNN {cudnn_version}), device cuda; host {cpu}" if gpu
          else f"device cpu; {cpu}")
    cfg = checkpoint_config(args.model)
    state = load_state(args.model)
    n_params = sum(t.numel() for t in build_model(cfg, state).parameters())
    image = read_image(args.image, cfg.image_size).to(args.device)
    print(f"{args.model}: {len(state)} tensors loaded into the reference with strict names; {n_params} parameters; "
          f"torch {torch.__version__}, {torch.get_num_threads()} threads; {on}", file=sys.stderr)

    # Once: what rayonet skips, on these weights and at random init, on the same image.
    skipped = {}
    for label, with_model in (("model", True), ("random_init", False)):
        if args.rayonet is None:
            break
        r = rayonet_call(args, ["forward"], ["--skip-stats", "--repeats", "1", "--warmup", "0"], model=with_model)
        skipped[label] = r["results"][0]["skipped_fraction"]

    # Every peer built, compiled and checked before the rounds.
    rows = []
    for case in args.cases:
        rows += forward_rows(cfg, state, args, image) if case == "forward" else train_rows(cfg, state, args, int(case[5:]))

    rounds = {"rayonet": [], "peers": [], "rayonet_raw": []}
    for k in range(args.pairs):
        print(f"round {k + 1}/{args.pairs}", file=sys.stderr, flush=True)
        if args.rayonet is not None:
            ours = rayonet_call(args, rayonet_cases(args),
                                ["--repeats", str(args.repeats), "--warmup", str(args.warmup)])
            rounds["rayonet_raw"].append(ours)
            rounds["rayonet"].append({r["name"]: r["ms"] for r in ours["results"]})
        theirs = {}
        for r in rows:
            if "run" in r:
                cudnn_mode(set(r["options"]))
                ms, spread = time_median(r["run"], args.warmup, args.repeats, args.device)
                theirs.setdefault(r["case"], {})[r["config"]] = ms
                print(f"  {r['case']:8s} {r['config']:40s} {ms:10.1f} ms ({100 * spread:.0f}% spread)",
                      file=sys.stderr, flush=True)
        rounds["peers"].append(theirs)
        if args.rayonet is not None:
            print("  rayonet " + ", ".join(f"{n} {ms:.1f} ms" for n, ms in rounds["rayonet"][-1].items()),
                  file=sys.stderr)
    cudnn_mode(set())
    load_after = os.getloadavg()
    summary = summarise(args, rounds, rows)

    first = rounds["rayonet_raw"][0] if rounds["rayonet_raw"] else None
    ran = f"rayonet {first['rayonet_version']} on {first['device']}" if first else "rayonet not run (--rayonet none)"
    print(f"\n{ran}; PyTorch {torch.__version__} on {on}; "
          f"{args.pairs} interleaved rounds, each a median of {args.repeats} calls after {args.warmup} warm-up; "
          f"weights {args.model}; forward input {args.image}; load average {load_before[0]:.2f} before, "
          f"{load_after[0]:.2f} after ({args.note})")
    if skipped:
        print(f"rayonet's zero skipping leaves out {100 * skipped['model']:.1f}% of the mixer and decoder's "
              f"multiply-adds on these weights, {100 * skipped['random_init']:.1f}% at random init (same image)")
    print("\nevery peer configuration (ms, median over rounds):")
    for r in rows:
        if "run" in r:
            print(f"  {r['case']:8s} {r['config']:40s} {statistics.median(x[r['case']][r['config']] for x in rounds['peers']):10.1f}")
        else:
            print(f"  {r['case']:8s} {r['config']:40s}   {'WRONG' if 'wrong' in r else 'skipped'}: "
                  f"{r.get('wrong') or r['skipped']}")
    if args.rayonet is None:
        print("\n| case | best peer | peer ms |")
        print("| --- | --- | ---: |")
        for s in summary:
            print(f"| {s['case']} | {s['best_peer']} | {s['best_peer_ms']:.1f} |")
    else:
        print("\n| case | rayonet | rayonet ms | best peer | peer ms | rayonet / peer | range over rounds |")
        print("| --- | --- | ---: | --- | ---: | ---: | ---: |")
        for s in summary:
            print(f"| {s['case']} | {s['rayonet_case']} | {s['rayonet_ms']:.1f} | {s['best_peer']} "
                  f"| {s['best_peer_ms']:.1f} | {s['ratio']:.2f} | {s['ratio_min']:.2f}–{s['ratio_max']:.2f} |")
        print("(rayonet / peer below 1: rayonet is faster)")

    out = {"date": started.isoformat(timespec="seconds"), "command": sys.argv, "commit": commit(), "machine": cpu,
           "cpu_count": os.cpu_count(), "threads": args.threads, "device": args.device, "gpu": gpu,
           "cuda_version": cuda_version, "cudnn_version": cudnn_version,
           "tf32": False if args.device == "cuda" else None, "rayonet": args.rayonet,
           "peers_skipped": peers_skipped, "note": args.note,
           "load_average_before": load_before, "load_average_after": load_after, "versions": versions(),
           "model": args.model, "image": args.image, "parameters": n_params, "pairs": args.pairs,
           "repeats": args.repeats, "warmup": args.warmup, "quick": args.quick, "skipped_fraction": skipped or None,
           "peers": [{k: v for k, v in r.items() if k != "run"} for r in rows], "rounds": rounds, "summary": summary}
    path = pathlib.Path(args.json_out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}", file=sys.stderr)
    shutil.rmtree(args.onnx_dir, ignore_errors=True)
    if any("wrong" in r for r in rows):
        sys.exit(f"wrong results: {', '.join(r['case'] + ' ' + r['config'] for r in rows if 'wrong' in r)}")


if __name__ == "__main__":
    try:
        main()
    except subprocess.CalledProcessError as e:
        print(f"rayonet failed: {e}", file=sys.stderr)
        sys.exit(1)
    except Exception:
        traceback.print_exc()
        sys.exit(1)

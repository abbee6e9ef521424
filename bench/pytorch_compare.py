#!/usr/bin/env python3
"""rayonet next to PyTorch on the CPU or a CUDA GPU: the same three cases, timed the same way.

    /work/venv-torch/bin/python bench/pytorch_compare.py [--rayonet ./build/bin/rayonet] [--device cpu|cuda]
        [--model CKPT.safetensors] [--runs K] [--repeats N] [--warmup W]
        [--cases forward,train8,train64] [--configs eager,inference_mode,...] [--json OUT]

Cases (as `rayonet bench model`, see bench/bench_model.hpp):
  forward  eval forward of one image at S = 128: the encoder once, then the decoder over the
           16384 rays (128 samples each), sigmoid included; no marching cubes.
  trainB   one training step at B images x 1024 rays: train-mode forward, BCE on logits
           (summed over samples, averaged over rays), backward, torch.optim.Adam(lr=1e-4).
Inputs are synthetic (random image, uv in [0, 1], 0/1 occupancies), built before timing.

The network is tests/reference/rayonet_reference.py (imported, not copied). With --model its
weights are the checkpoint's, loaded with strict names; otherwise it keeps PyTorch's own
initialisation (not rayonet's): the time of these dense kernels does not depend on the values.

PyTorch configurations (each case reports every one, and PyTorch's best):
  eager           plain eager mode (forward under torch.no_grad())
  inference_mode  forward under torch.inference_mode()
  channels_last   encoder weights and image in channels_last (forward under inference_mode)
  ray_path        training only: the reference modules, but C sampled at the rays before
                  conv_local, as rayonet trains (core/model/encoder.hpp: encoder_local_at_rays);
                  the reference module builds conv_local's full 112 x 112 map per image
  compile         torch.compile of the model (forward under inference_mode); a failure is
                  reported as skipped with its reason
  cudnn_benchmark CUDA only: eager with torch.backends.cudnn.benchmark = True (cuDNN times its
                  convolution algorithms on the first calls, the warm-up, and keeps the fastest)
With --device cuda the default configurations are eager, channels_last, compile and
cudnn_benchmark; every tensor and the model live on the GPU, and each timed region starts
and ends with torch.cuda.synchronize() (CUDA launches are asynchronous). rayonet picks its
device itself (--device or $RAYONET_DEVICE of the rayonet command).
The forward runs the decoder in 1024-ray chunks and as one 16384-ray batch, each a separate
row (rayonet's default is 4096-ray passes: ReconstructOptions::ray_batch).

Each run calls `rayonet bench model --json` first, then times PyTorch, one after the other
(never at the same time; both use every core). --runs K repeats the whole comparison and
reports the median ratio and its range over the runs. ratio = PyTorch best / rayonet: above 1
means rayonet is faster.
"""
import argparse
import dataclasses
import gc
import json
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time
import traceback

import torch
import torch.nn.functional as F

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "reference"))
from rayonet_reference import Config, RayONet, ray_loss, sample_local  # noqa: E402

ALL_CONFIGS = ["eager", "inference_mode", "channels_last", "ray_path", "compile", "cudnn_benchmark"]
CPU_CONFIGS = ["eager", "inference_mode", "channels_last", "ray_path", "compile"]
CUDA_CONFIGS = ["eager", "channels_last", "compile", "cudnn_benchmark"]
FORWARD_CONFIGS = {"eager", "inference_mode", "channels_last", "compile", "cudnn_benchmark"}
TRAIN_CONFIGS = {"eager", "channels_last", "ray_path", "compile", "cudnn_benchmark"}


class Skipped(Exception):
    pass


# ---- the network and its weights ----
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


def load_weights(model, path):
    """The checkpoint's state_dict with strict names (every name on both sides must match)."""
    from safetensors.torch import load_file
    state = {k: v for k, v in load_file(path).items() if not k.startswith("optimizer.")}
    state = {k: v.to(torch.int64) if k.endswith("num_batches_tracked") else v.float() for k, v in state.items()}
    result = model.load_state_dict(state, strict=True)
    assert not result.missing_keys and not result.unexpected_keys, result
    return len(state)


def build_model(cfg, args):
    torch.manual_seed(args.seed)
    model = RayONet(cfg)
    if args.model:
        load_weights(model, args.model)
    return model.to(args.device)


def cudnn_benchmark(args, config):
    """Sets cuDNN's benchmark mode for this configuration (off for every other one)."""
    if config == "cudnn_benchmark" and args.device != "cuda":
        raise Skipped("cudnn_benchmark needs --device cuda")
    torch.backends.cudnn.benchmark = config == "cudnn_benchmark"


# ---- timing ----
def synchronize(device):
    if device == "cuda":
        torch.cuda.synchronize()


def time_median(fn, warmup, repeats, device):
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


def shapes(args, cfg):
    quick = args.quick
    return {"S": 16 if quick else 128, "chunk": 64 if quick else 1024, "rays": 64 if quick else 1024,
            "image": cfg.image_size, "M": cfg.samples}


# ---- forward: one image at S = 128, as core/inference/reconstruct.cpp ----
def forward_rows(cfg, args, configs, gen):
    sh = shapes(args, cfg)
    S, size = sh["S"], sh["image"]
    image = torch.rand(1, 3, size, size, generator=gen).to(args.device)
    ray = torch.arange(S * S)
    p_all = torch.stack([(ray % S).float() / (S - 1), (ray // S).float() / (S - 1)], dim=1).unsqueeze(0)
    p_all = p_all.to(args.device)
    s = torch.tensor([cfg.default_scale]).to(args.device)
    rows = []
    for config in [c for c in configs if c in FORWARD_CONFIGS]:
        for chunk in (sh["chunk"], S * S):
            name = f"{config}/{chunk}-ray batches" if chunk < S * S else f"{config}/one {chunk}-ray batch"
            try:
                cudnn_benchmark(args, config)
                model = build_model(cfg, args).eval()
                img = image
                if config == "channels_last":
                    model.encoder = model.encoder.to(memory_format=torch.channels_last)
                    img = image.contiguous(memory_format=torch.channels_last)
                encoder, decoder = model.encoder, model.decoder
                if config == "compile":
                    encoder, decoder = torch.compile(encoder), torch.compile(decoder)
                grad_ctx = torch.no_grad if config in ("eager", "cudnn_benchmark") else torch.inference_mode

                def run():
                    with grad_ctx():
                        z, local = encoder(img)
                        out = []
                        for b in range(0, S * S, chunk):
                            p = p_all[:, b:b + chunk]
                            out.append(torch.sigmoid(decoder(p, sample_local(local, p), z, s)))
                        return torch.cat(out, dim=1)

                ms, spread = time_median(run, args.warmup, args.repeats, args.device)
                rows.append({"case": "forward", "config": name, "ms": ms, "spread": spread})
            except Exception as e:  # a configuration that does not work here is reported, not fatal
                rows.append({"case": "forward", "config": name, "skipped": reason(e)})
            finally:
                model = encoder = decoder = None
                if config == "compile":
                    torch._dynamo.reset()
                gc.collect()
    return rows


# ---- training step at B images x 1024 rays ----
def ray_path_forward(model, image, p, s):
    """The reference modules in the order rayonet trains them: C is sampled at the rays from
    the 512-channel concatenation and conv_local runs on the B*T sampled rows only, which
    equals sampling conv_local's full map (both steps are linear; SPEC section 1)."""
    enc = model.encoder
    mean = torch.tensor((0.485, 0.456, 0.406), dtype=image.dtype, device=image.device).view(1, 3, 1, 1)
    std = torch.tensor((0.229, 0.224, 0.225), dtype=image.dtype, device=image.device).view(1, 3, 1, 1)
    x = (image - mean) / std
    f = enc.features
    f0 = F.relu(f.bn1(f.conv1(x)))
    f1 = f.layer1(F.max_pool2d(f0, 3, 2, 1))
    f2 = f.layer2(f1)
    f3 = f.layer3(f2)
    f4 = f.layer4(f3)
    z = enc.fc_global(enc.fc(f4.mean(dim=(2, 3))))
    size = f0.shape[-2:]
    up = [F.interpolate(t, size=size, mode="bilinear", align_corners=True) for t in (f1, f2, f3)]
    grid = (2.0 * p - 1.0).unsqueeze(2)
    sampled = F.grid_sample(torch.cat([f0] + up, dim=1), grid, mode="bilinear", padding_mode="border",
                            align_corners=True)  # [B, 512, T, 1]
    c_p = F.normalize(enc.conv_local(sampled).squeeze(3).transpose(1, 2), dim=2)
    return model.decoder(p, c_p, z, s)


def train_rows(cfg, args, configs, batch, gen):
    sh = shapes(args, cfg)
    T, size, M = sh["rays"], sh["image"], sh["M"]
    image = torch.rand(batch, 3, size, size, generator=gen).to(args.device)
    p = torch.rand(batch, T, 2, generator=gen).to(args.device)
    s = torch.full((batch,), cfg.default_scale).to(args.device)
    occ = (torch.rand(batch, T, M, generator=gen) > 0.5).float().to(args.device)
    rows = []
    for config in [c for c in configs if c in TRAIN_CONFIGS]:
        try:
            cudnn_benchmark(args, config)
            model = build_model(cfg, args).train()
            img = image
            if config == "channels_last":
                model.encoder = model.encoder.to(memory_format=torch.channels_last)
                img = image.contiguous(memory_format=torch.channels_last)
            opt = torch.optim.Adam(model.parameters(), lr=1e-4)
            if config == "ray_path":
                net = lambda a, b, c: ray_path_forward(model, a, b, c)  # noqa: E731
            elif config == "compile":
                net = torch.compile(model)
            else:
                net = model

            def step():
                opt.zero_grad(set_to_none=True)
                loss = ray_loss(net(img, p, s), occ)
                loss.backward()
                opt.step()

            ms, spread = time_median(step, args.warmup, args.repeats, args.device)
            rows.append({"case": f"train{batch}", "config": config, "ms": ms, "spread": spread})
        except Exception as e:
            rows.append({"case": f"train{batch}", "config": config, "skipped": reason(e)})
        finally:
            model = opt = net = None
            if config == "compile":
                torch._dynamo.reset()
            gc.collect()
    return rows


def reason(e):
    text = f"{type(e).__name__}: {e}".strip().splitlines()
    return text[0][:300] if text else type(e).__name__


def pytorch_rows(cfg, args):
    gen = torch.Generator().manual_seed(args.seed)
    rows = []
    for case in args.cases:
        got = (forward_rows(cfg, args, args.configs, gen) if case == "forward"
               else train_rows(cfg, args, args.configs, int(case[5:]), gen))
        for r in got:
            what = f"{r['ms']:10.1f} ms ({100 * r['spread']:.0f}% spread)" if "ms" in r else "skipped: " + r["skipped"]
            print(f"  pytorch {case:8s} {r['config']:34s} {what}", file=sys.stderr, flush=True)
        rows += got
    return rows


def rayonet_results(args):
    if args.rayonet == "none":  # PyTorch alone, e.g. where rayonet does not run on the device
        return {"rayonet_version": "(not run)", "device": "(not run)", "results": []}
    cmd = [args.rayonet, "bench", "model", "--json", "--repeats", str(args.repeats), "--warmup", str(args.warmup),
           "--cases", ",".join(args.cases), "--seed", str(args.seed)]
    if args.model:
        cmd += ["--model", args.model]
    if args.quick:
        cmd += ["--quick"]
    print("  " + " ".join(cmd), file=sys.stderr, flush=True)
    out = subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True).stdout
    return json.loads(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rayonet", default="./build/bin/rayonet", help="the rayonet binary ('none': PyTorch alone)")
    ap.add_argument("--model", help="a rayonet checkpoint (.safetensors): both sides run its weights")
    ap.add_argument("--runs", type=int, default=1, help="repeat the whole comparison K times")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per case and configuration (median)")
    ap.add_argument("--warmup", type=int, default=2, help="untimed runs first")
    ap.add_argument("--cases", default="forward,train8,train64")
    ap.add_argument("--device", choices=["cpu", "cuda"], default="cpu", help="where PyTorch runs")
    ap.add_argument("--configs", help="PyTorch configurations to try (default: the device's, see above)")
    ap.add_argument("--threads", type=int, default=os.cpu_count(), help="torch threads (default: all cores)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="tiny network and shapes on both sides (a smoke test)")
    ap.add_argument("--json", dest="json_out", help="write everything measured to this file")
    args = ap.parse_args()
    args.cases = [c for c in args.cases.split(",") if c]
    args.configs = ([c for c in args.configs.split(",") if c] if args.configs
                    else CUDA_CONFIGS if args.device == "cuda" else CPU_CONFIGS)
    for c in args.cases:
        if c != "forward" and not (c.startswith("train") and c[5:].isdigit() and int(c[5:]) > 0):
            ap.error(f"unknown case {c!r}: forward or train<B>")
    for c in args.configs:
        if c not in ALL_CONFIGS:
            ap.error(f"unknown configuration {c!r}: {', '.join(ALL_CONFIGS)}")

    if args.device == "cuda" and not torch.cuda.is_available():
        ap.error(f"--device cuda: torch {torch.__version__} sees no CUDA device")
    torch.set_num_threads(args.threads)
    cfg = checkpoint_config(args.model) if args.model else (Config.tiny() if args.quick else Config())
    if args.model:  # the comparison's setup check: PyTorch takes every tensor of the checkpoint by name
        n = load_weights(RayONet(cfg), args.model)
        print(f"checkpoint {args.model}: {n} tensors loaded into the PyTorch reference with strict names",
              file=sys.stderr)
    n_params = sum(t.numel() for t in RayONet(cfg).parameters())
    gpu = torch.cuda.get_device_name() if args.device == "cuda" else None
    print(f"torch {torch.__version__} on {gpu or 'the CPU'}, {torch.get_num_threads()} threads, {n_params} parameters",
          file=sys.stderr)

    runs = []
    for k in range(args.runs):
        print(f"run {k + 1}/{args.runs}", file=sys.stderr, flush=True)
        ours = rayonet_results(args)
        theirs = pytorch_rows(cfg, args)
        runs.append({"rayonet": ours, "pytorch": theirs})

    # PyTorch's best per case: the configuration with the lowest median over the runs; the
    # ratio is taken per run against that configuration's time in the same run.
    summary = []
    for case in args.cases:
        per_config = {}
        for run in runs:
            for r in run["pytorch"]:
                if r["case"] == case and "ms" in r:
                    per_config.setdefault(r["config"], []).append(r["ms"])
        if not per_config:
            continue
        config = min(per_config, key=lambda c: statistics.median(per_config[c]))
        ours_ms, theirs_ms, ratios = [], [], []
        for run in runs:
            o = next((r for r in run["rayonet"]["results"] if r["name"] == case), None)
            t = next((r for r in run["pytorch"] if r["case"] == case and r["config"] == config and "ms" in r), None)
            if o and t:
                ours_ms.append(o["ms"])
                theirs_ms.append(t["ms"])
                ratios.append(t["ms"] / o["ms"])
        if ratios:
            summary.append({"case": case, "rayonet_ms": statistics.median(ours_ms),
                            "pytorch_best_ms": statistics.median(theirs_ms), "pytorch_best_config": config,
                            "ratio": statistics.median(ratios), "ratio_min": min(ratios), "ratio_max": max(ratios)})

    first = runs[0]["rayonet"]
    print(f"\nrayonet {first['rayonet_version']} on {first['device']}; torch {torch.__version__} on "
          f"{gpu or 'the CPU'} with {torch.get_num_threads()} threads; {args.runs} run(s), medians of {args.repeats} after {args.warmup} "
          f"warm-ups; weights: {args.model or 'random (each side its own init)'}")
    print("\nPyTorch, every configuration (ms, median over runs):")
    for case in args.cases:
        names = []
        for r in runs[0]["pytorch"]:
            if r["case"] == case and r["config"] not in names:
                names.append(r["config"])
        for name in names:
            got = [r for run in runs for r in run["pytorch"] if r["case"] == case and r["config"] == name]
            timed = [r["ms"] for r in got if "ms" in r]
            what = f"{statistics.median(timed):10.1f}" if timed else "   skipped: " + got[0]["skipped"]
            print(f"  {case:8s} {name:34s} {what}")
    if args.quick:
        print("\n--quick: the tiny network on tiny shapes (a smoke test of the tooling, not a comparison)")
    print(f"\n| case | rayonet ms | PyTorch best ms | PyTorch config | PyTorch / rayonet | range over runs |")
    print("| --- | ---: | ---: | --- | ---: | ---: |")
    for s in summary:
        print(f"| {s['case']} | {s['rayonet_ms']:.1f} | {s['pytorch_best_ms']:.1f} | {s['pytorch_best_config']} | "
              f"{s['ratio']:.2f} | {s['ratio_min']:.2f}–{s['ratio_max']:.2f} |")
    print("(ratio > 1: rayonet is faster)")

    if args.json_out:
        out = {"torch_version": torch.__version__, "torch_threads": torch.get_num_threads(),
               "device": args.device, "gpu": gpu, "cuda_version": torch.version.cuda,
               "cpu": platform.processor() or platform.machine(), "cpu_count": os.cpu_count(),
               "model": args.model, "parameters": n_params, "repeats": args.repeats, "warmup": args.warmup,
               "quick": args.quick, "runs": runs, "summary": summary}
        pathlib.Path(args.json_out).write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json_out}", file=sys.stderr)


if __name__ == "__main__":
    try:
        main()
    except subprocess.CalledProcessError as e:
        print(f"rayonet failed: {e}", file=sys.stderr)
        sys.exit(1)
    except Exception:
        traceback.print_exc()
        sys.exit(1)

#!/usr/bin/env python3
"""Interleaved A/B of one `rayonet bench` command: this tree's build against an earlier commit.

    python3 bench/ab_compare.py --old REV [--rounds 5] -- bench model --cases forward \\
        --model models/rayonet-demo.safetensors --image examples/images/chair.png --repeats 5
    python3 bench/ab_compare.py --old-kernels REV -- bench kernels --only gemm

--old REV builds REV's `rayonet` once into build-ab/<commit>/ (or --work's; ccache is used
when it is installed) and times that binary; --old-kernels REV times this tree's binary with REV's
kernels/ through RAYONET_KERNEL_DIR (a change to kernels alone). Each round runs both sides
once, the side that goes first alternating, each with --json added; the machine's speed drifts
from minute to minute, so only the ratio within a round is compared. Printed per case: each
side's median over the rounds, new / old per round, their median and range. Arguments after
`--` go to both sides unchanged and run from the repository root.
"""
import argparse
import io
import json
import os
import shutil
import statistics
import subprocess
import sys
import tarfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def git(*args):
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True, text=True).stdout.strip()


def export_tree(rev, paths, dest):
    """REV's files under `paths` (all of them when empty), extracted into dest."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev, *paths], check=True,
                             capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        try:
            tar.extractall(dest, filter="data")
        except TypeError:  # Python before 3.11.4 has no extraction filters
            tar.extractall(dest)


def build_old(commit, work):
    """The rayonet binary of `commit`, built once under <work>/<commit>/."""
    base = work / commit
    binary = base / "build" / "bin" / "rayonet"
    if binary.exists():
        return binary
    src = base / "src"
    if src.exists():
        shutil.rmtree(src)
    src.mkdir(parents=True)
    export_tree(commit, [], src)
    env = dict(os.environ)
    configure = ["cmake", "-S", str(src), "-B", str(base / "build"), "-DCMAKE_BUILD_TYPE=Release"]
    if shutil.which("ccache"):
        configure.append("-DCMAKE_CXX_COMPILER_LAUNCHER=ccache")
        env["CCACHE_BASEDIR"] = str(base)  # paths relative to the tree, so both trees share hits
    print(f"building {commit[:10]} into {base / 'build'} ...", file=sys.stderr, flush=True)
    subprocess.run(configure, check=True, env=env, stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", str(base / "build"), "-j", str(os.cpu_count() or 2), "--target", "rayonet"],
                   check=True, env=env, stdout=subprocess.DEVNULL)
    return binary


def run_side(binary, bench_args, env):
    out = subprocess.run([str(binary), *bench_args, "--json"], cwd=ROOT, env=env, check=True, capture_output=True,
                         text=True).stdout
    return {f"{r.get('group', '')} {r['name']}".strip(): r["ms"] for r in json.loads(out)["results"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    side = ap.add_mutually_exclusive_group(required=True)
    side.add_argument("--old", metavar="REV", help="commit whose rayonet binary is the old side")
    side.add_argument("--old-kernels", metavar="REV", help="commit whose kernels/ the old side runs")
    ap.add_argument("--new-bin", default=str(ROOT / "build" / "bin" / "rayonet"), help="the new side's binary")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--work", default=str(ROOT / "build-ab"), help="where the old side's build or kernels are kept")
    ap.add_argument("bench", nargs=argparse.REMAINDER, help="-- then the rayonet bench command")
    args = ap.parse_args()
    bench_args = args.bench[1:] if args.bench[:1] == ["--"] else args.bench
    if not bench_args or bench_args[0] != "bench":
        ap.error("give the rayonet command after --, starting with bench")
    if args.rounds < 1:
        ap.error("--rounds must be at least 1")

    new_env = dict(os.environ)
    old_env = dict(os.environ)
    rev = args.old or args.old_kernels
    commit = git("rev-parse", "--verify", rev + "^{commit}")
    if args.old:
        old_bin = build_old(commit, Path(args.work))
    else:
        old_bin = Path(args.new_bin)
        kernels = Path(args.work) / commit / "kernels-tree"
        if not (kernels / "kernels").exists():
            kernels.mkdir(parents=True, exist_ok=True)
            export_tree(commit, ["kernels"], kernels)
        old_env["RAYONET_KERNEL_DIR"] = str(kernels / "kernels")
        new_env.pop("RAYONET_KERNEL_DIR", None)
    sides = {"new": (Path(args.new_bin), new_env), "old": (old_bin, old_env)}

    # One untimed call per side first: kernel builds and caches are not the comparison.
    for binary, env in sides.values():
        run_side(binary, bench_args, env)
    times = {"new": [], "old": []}
    for r in range(args.rounds):
        order = ["new", "old"] if r % 2 == 0 else ["old", "new"]
        for name in order:
            binary, env = sides[name]
            times[name].append(run_side(binary, bench_args, env))
        print(f"round {r + 1}/{args.rounds} done", file=sys.stderr, flush=True)

    head = git("rev-parse", "--short", "HEAD")
    label = f"{commit[:10]}'s kernels in this tree's binary" if args.old_kernels else commit[:10]
    print(f"new: {args.new_bin} (tree at {head}); old: {label}; {args.rounds} interleaved rounds")
    print(f"{'case':<70} {'new ms':>10} {'old ms':>10} {'new/old':>8}  range")
    for case in times["new"][0]:
        if not all(case in t for t in times["new"] + times["old"]):
            continue
        new = [t[case] for t in times["new"]]
        old = [t[case] for t in times["old"]]
        ratios = [n / o for n, o in zip(new, old)]
        print(f"{case:<70} {statistics.median(new):>10.2f} {statistics.median(old):>10.2f} "
              f"{statistics.median(ratios):>8.3f}  {min(ratios):.3f}-{max(ratios):.3f}")


if __name__ == "__main__":
    main()

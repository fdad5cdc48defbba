"""Benchmark of the loading modes: the same sweep of the seed's cycle for an equal-biaxial film, a
pure-shear strip and a uniaxial strip, and the equal-biaxial sweep against an earlier commit.

Each run is a fresh interpreter timing one sweep of an N x N (lambda_m, phi_in) grid of the seed config
(`deg sweep`'s code, ``sweeps.run_sweep``); runs are interleaved, and each figure is the median over
``--runs`` runs, so every mode sees the same machine load. The pure-shear strip is the same film
clamped at ``--transverse-stretch``. With ``--baseline REV`` the equal-biaxial sweep also runs from a
git worktree of REV (for instance the commit before the loading modes), interleaved with the others.
Ends with one line:

    bench_loading: equibiaxial=<designs/s> pure_shear=<designs/s> ratio=<ps/eb> uniaxial=<designs/s>
    uniaxial_ratio=<ua/eb> [baseline=<designs/s> eb_over_baseline=<x>]

(targets: ratio >= 0.8; uniaxial_ratio >= 0.3; eb_over_baseline >= 1 within the noise).

Each child process keeps the memory it frees for its next arrays, as the ``deg`` command does
(``degcli.reuse_freed_memory``; ``--no-reuse-memory``: glibc's default, as a library user's process has it).

Usage: python scripts/bench_loading.py [--steps N] [--runs R] [--transverse-stretch C] [--baseline REV]
       [--no-reuse-memory]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

from benchlib import REPO, remove_worktree, worktree


CHILD = """
import sys, time
import degcli
if sys.argv[4] == "1":
    try:
        degcli.reuse_freed_memory()  # as the deg command does
    except AttributeError:  # (a baseline from before it)
        pass
from degcli.design import Design
from degcli.sweeps import make_axis, run_sweep
steps, mode, c = int(sys.argv[1]), sys.argv[2], float(sys.argv[3])
design = Design.load("configs/vhb4910.toml")
if mode == "pure_shear":
    design = design.replace(loading=mode, transverse_stretch=c)
elif mode != "equibiaxial":
    design = design.replace(loading=mode)
axes = [make_axis(design, "lambda_m", steps=steps), make_axis(design, "phi_in", "0.5 kV", "6 kV", steps=steps)]
run_sweep(design, [make_axis(design, "lambda_m", steps=4), make_axis(design, "phi_in", steps=4)])  # warm
t0 = time.perf_counter()
cols = run_sweep(design, axes)
print(time.perf_counter() - t0, float(cols["energy_J.harvested"].sum()))
"""


def seconds(cwd: Path, steps: int, mode: str, c: float, reuse: bool = True) -> float:
    res = subprocess.run([sys.executable, "-c", CHILD, str(steps), mode, str(c), str(int(reuse))], cwd=cwd, capture_output=True,
                         text=True, check=True)
    return float(res.stdout.split()[0])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="grid points per axis (N x N designs)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--transverse-stretch", type=float, default=2.0)
    ap.add_argument("--baseline", metavar="REV", help="also time the equal-biaxial sweep of commit REV, interleaved")
    ap.add_argument("--no-reuse-memory", action="store_true",
                    help="leave glibc's allocator as it is (the deg command keeps freed blocks: degcli.memory)")
    args = ap.parse_args(argv)
    runs = {"equibiaxial": (REPO, "equibiaxial"), "pure_shear": (REPO, "pure_shear"), "uniaxial": (REPO, "uniaxial")}
    base = None
    if args.baseline:
        base = worktree(args.baseline, "bench_loading")
        runs["baseline"] = (base, "equibiaxial")
    times = {k: [] for k in runs}
    try:
        for _ in range(args.runs):
            for key, (cwd, mode) in runs.items():
                times[key].append(seconds(cwd, args.steps, mode, args.transverse_stretch, not args.no_reuse_memory))
    finally:
        if base is not None:
            remove_worktree(base)
    n = args.steps**2
    rate = {k: n / statistics.median(t) for k, t in times.items()}
    for k, t in times.items():
        print(f"{k}: {n} designs, median {statistics.median(t):.3f} s over {args.runs} runs "
              f"(min {min(t):.3f}, max {max(t):.3f}): {rate[k]:.0f} designs/s")
    line = (f"bench_loading: equibiaxial={rate['equibiaxial']:.0f} pure_shear={rate['pure_shear']:.0f} "
            f"ratio={rate['pure_shear'] / rate['equibiaxial']:.3f} uniaxial={rate['uniaxial']:.0f} "
            f"uniaxial_ratio={rate['uniaxial'] / rate['equibiaxial']:.3f}")
    if base is not None:
        line += f" baseline={rate['baseline']:.0f} eb_over_baseline={rate['equibiaxial'] / rate['baseline']:.3f}"
    print(line)


if __name__ == "__main__":
    main()

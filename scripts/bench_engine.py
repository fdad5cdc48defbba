"""Benchmark of the compiled engine of cycles in time against the numpy engine (the reference), in one run.

On configs/vhb4910_viscoelastic.toml (the seed cycle in time: three branches, leakage, 1 Hz), each
measured with ``deg.using_engine("numpy")`` and ``deg.using_engine("compiled")`` in this process (the
compiled kernels' first call, which loads, builds or compiles them, is made before any timing):

- one design in time, in-process (``deg.run_cycle``): R rounds, each one numpy run and 20 compiled ones, so a
  change of the machine's pace moves both alike; the medians;
- ``deg.optimize(design, ["phi_in", ("lambda_m", 3, 5)], objective="power")`` (as ``deg optimize
  --objective power --vary phi_in --vary lambda_m=3..5``), with the optima's difference;
- a streamed sweep in time of N values of phi_in (``sweeps.stream_sweep`` as ``deg sweep`` runs it: chunks
  on a process per core), in designs/s;
- ``deg cycle run configs/vhb4910_viscoelastic.toml --no-plot`` as a whole process (CPU time, medians of
  interleaved runs): with ``DEG_ENGINE=numpy``, with ``=compiled`` (the default where numba is installed: the
  kernels built ahead of time, ``core.prebuilt``), with numba's own kernels (``DEG_PREBUILT=0``: jit) and,
  with ``--baseline REV``, the commit REV from a git worktree;
- the start-up, each in a fresh process of its own: ``import numba`` and numba's kernels' first run beyond
  their second (jit); finding and loading the extension, and its first run beyond its second (prebuilt).

One line each:

    bench_engine_one: numpy_ms=<ms> compiled_ms=<ms> ratio=<x>
    bench_engine_optimize: numpy_s=<s> compiled_s=<s> ratio=<x> best_rel_diff=<x>
    bench_engine_sweep: designs=<n> numpy_rate=<designs/s> compiled_rate=<designs/s> ratio=<x>
    bench_engine_process: numpy_s=<s> compiled_s=<s> jit_s=<s> [baseline_s=<s> compiled_vs_baseline=<x>]
    bench_engine_startup: import_numba_s=<s> jit_first_call_s=<s> prebuilt_load_s=<s> prebuilt_first_call_s=<s>

Usage: python scripts/bench_engine.py [--sweep N] [--repeat R] [--skip-optimize] [--skip-process] [--baseline REV]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "configs" / "vhb4910_viscoelastic.toml"


def _timed(f, repeat=1):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _process_seconds(repeat: int, baseline: Path | None) -> dict[str, float]:
    """CPU seconds (user + system: less moved by the machine's other load than wall time) of ``deg cycle run
    EXAMPLE --no-plot`` per variant, medians of interleaved runs: numpy, compiled (on the kernels built ahead of
    time), jit (numba's kernels: ``DEG_PREBUILT=0``) and the baseline."""
    cmd = [sys.executable, "-m", "degcli", "cycle", "run", str(EXAMPLE), "--no-plot"]
    base = {k: v for k, v in os.environ.items() if k not in ("DEG_ENGINE", "DEG_PREBUILT", "PYTHONPATH")}
    variants = {"numpy": ({**base, "DEG_ENGINE": "numpy"}, ROOT), "compiled": ({**base, "DEG_ENGINE": "compiled"}, ROOT),
                "jit": ({**base, "DEG_ENGINE": "compiled", "DEG_PREBUILT": "0"}, ROOT)}
    if baseline is not None:
        variants["baseline"] = ({**base, "PYTHONPATH": str(baseline)}, baseline)
    times = {k: [] for k in variants}
    for r in range(repeat + 1):
        for name, (env, cwd) in variants.items():
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, check=True)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            if r:  # the first round warms the file cache
                times[name].append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    return {k: statistics.median(v) for k, v in times.items()}


def _startup(prebuilt: bool) -> tuple[float, float]:
    """In a fresh process: (loading the kernels: importing numba, or the extension built ahead of time, found and
    loaded; the compiled engine's first run beyond its second) [s]."""
    code = ("import time; t0 = time.perf_counter(); import numba; t1 = time.perf_counter()\n" if not prebuilt else
            "import time; from degcli.core import prebuilt; t0 = time.perf_counter(); prebuilt.kernels(); "
            "t1 = time.perf_counter()\n")
    code += ("import degcli as deg\n"
             f"d = deg.load({str(EXAMPLE)!r}); times = []\n"
             "for _ in range(2):\n"
             "    t = time.perf_counter()\n"
             "    with deg.using_engine('compiled'): deg.run_cycle(d)\n"
             "    times.append(time.perf_counter() - t)\n"
             "print(t1 - t0, times[0] - times[1])")
    env = {k: v for k, v in os.environ.items() if k != "DEG_PREBUILT"}
    if not prebuilt:
        env["DEG_PREBUILT"] = "0"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout.split()
    return float(out[0]), float(out[1])


def _one_design(design, repeat: int) -> dict[str, tuple]:
    """One design in time by each engine, interleaved: ``repeat`` rounds of a numpy run and 20 compiled ones.
    {engine: (times [s], the last run)}."""
    import degcli as deg

    times, runs = {"numpy": [], "compiled": []}, {}
    for _ in range(repeat):
        for name, count in (("numpy", 1), ("compiled", 20)):
            with deg.using_engine(name):
                for _ in range(count):
                    t0 = time.perf_counter()
                    runs[name] = deg.run_cycle(design)
                    times[name].append(time.perf_counter() - t0)
    return {name: (times[name], runs[name]) for name in times}


def main(argv=None):
    import degcli as deg
    from degcli.sweeps import make_axis, stream_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", type=int, default=2048, help="designs of the streamed sweep in time")
    ap.add_argument("--repeat", type=int, default=5, help="runs of the one design and of the process (median)")
    ap.add_argument("--skip-optimize", action="store_true", help="leave out the optimisation (the longest part)")
    ap.add_argument("--skip-process", action="store_true", help="leave out the whole processes and the start-up")
    ap.add_argument("--baseline", metavar="REV", help="also time the whole process of the commit REV (a git worktree)")
    args = ap.parse_args(argv)

    design = deg.load(EXAMPLE)
    with deg.using_engine("compiled"):
        deg.run_cycle(design)  # the kernels loaded (or compiled) before any timing
    one, opt, rate = {}, {}, {}
    for name in ("numpy", "compiled"):
        with deg.using_engine(name):
            deg.run_cycle(design)
    for name, (times, run) in _one_design(design, args.repeat).items():
        one[name] = statistics.median(times)
        print(f"one design in time ({name}): {one[name] * 1e3:.2f} ms (median of {len(times)}, fastest "
              f"{min(times) * 1e3:.2f} ms), harvested {run.harvested_J!r} J")
    print(f"bench_engine_one: numpy_ms={one['numpy'] * 1e3:.2f} compiled_ms={one['compiled'] * 1e3:.2f} "
          f"ratio={one['numpy'] / one['compiled']:.1f}")

    if not args.skip_optimize:
        for name in ("numpy", "compiled"):
            with deg.using_engine(name):
                opt[name] = _timed(lambda: deg.optimize(design, ["phi_in", ("lambda_m", 3.0, 5.0)], objective="power"))
            best = opt[name][1]
            print(f"optimize --objective power --vary phi_in --vary lambda_m=3..5 ({name}): {opt[name][0]:.2f} s, "
                  f"best {best.objective!r} at {best.best}")
        a, b = opt["numpy"][1], opt["compiled"][1]
        diff = max([abs(a.objective / b.objective - 1)]
                   + [abs(a.best[k] / b.best[k] - 1) for k in a.best if isinstance(a.best[k], float) and b.best[k]])
        print(f"bench_engine_optimize: numpy_s={opt['numpy'][0]:.2f} compiled_s={opt['compiled'][0]:.2f} "
              f"ratio={opt['numpy'][0] / opt['compiled'][0]:.1f} best_rel_diff={diff:.2e}")

    axes = [make_axis(design, "phi_in", "1 kV", "5.9 kV", steps=args.sweep)]
    summaries = {}
    for name in ("numpy", "compiled"):
        os.environ["DEG_ENGINE"] = name  # the workers read it too
        with deg.using_engine(name):
            seconds, summaries[name] = _timed(lambda: stream_sweep(design, axes))
        rate[name] = args.sweep / seconds
        print(f"streamed sweep in time of {args.sweep} designs ({name}): {rate[name]:.0f} designs/s")
    os.environ.pop("DEG_ENGINE")
    print(f"bench_engine_sweep: designs={args.sweep} numpy_rate={rate['numpy']:.0f} "
          f"compiled_rate={rate['compiled']:.0f} ratio={rate['compiled'] / rate['numpy']:.2f}")

    if args.skip_process:
        return 0
    checkout = None
    if args.baseline:
        sys.path.insert(0, str(ROOT / "scripts"))
        from benchlib import remove_worktree, worktree

        checkout = worktree(args.baseline, "bench_engine")
    try:
        proc = _process_seconds(args.repeat, checkout)
    finally:
        if checkout is not None:
            remove_worktree(checkout)
    tail = (f" baseline_s={proc['baseline']:.2f} compiled_vs_baseline={proc['compiled'] / proc['baseline']:.2f}"
            if "baseline" in proc else "")
    print(f"bench_engine_process: numpy_s={proc['numpy']:.2f} compiled_s={proc['compiled']:.2f} "
          f"jit_s={proc['jit']:.2f}{tail}")
    (import_s, first_s), (load_s, prebuilt_first_s) = _startup(False), _startup(True)
    print(f"bench_engine_startup: import_numba_s={import_s:.3f} jit_first_call_s={first_s:.3f} "
          f"prebuilt_load_s={load_s:.4f} prebuilt_first_call_s={prebuilt_first_s:.4f}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())

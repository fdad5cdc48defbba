"""Benchmark of the compiled engine of cycles in time against the numpy engine (the reference), in one run.

On configs/vhb4910_viscoelastic.toml (the seed cycle in time: three branches, leakage, 1 Hz), each
measured with ``deg.using_engine("numpy")`` and then ``deg.using_engine("compiled")`` in this process
(the compiled kernels' first call, which loads or compiles them, is made before any timing):

- one design in time, in-process (``deg.run_cycle``), the median of several runs;
- ``deg.optimize(design, ["phi_in", ("lambda_m", 3, 5)], objective="power")`` (as ``deg optimize
  --objective power --vary phi_in --vary lambda_m=3..5``), with the optima's difference;
- a streamed sweep in time of N values of phi_in (``sweeps.stream_sweep`` as ``deg sweep`` runs it: chunks
  on a process per core), in designs/s;
- ``deg cycle run configs/vhb4910_viscoelastic.toml --no-plot`` as a whole process under each engine
  (``DEG_ENGINE``), with ``import numba`` and the kernels' first call timed in fresh processes of their own.

One line each:

    bench_engine_one: numpy_ms=<ms> compiled_ms=<ms> ratio=<x>
    bench_engine_optimize: numpy_s=<s> compiled_s=<s> ratio=<x> best_rel_diff=<x>
    bench_engine_sweep: designs=<n> numpy_rate=<designs/s> compiled_rate=<designs/s> ratio=<x>
    bench_engine_process: numpy_s=<s> compiled_s=<s> ratio=<x>
    bench_engine_startup: import_numba_s=<s> first_call_s=<s>

Usage: python scripts/bench_engine.py [--sweep N] [--repeat R] [--skip-optimize]
"""

from __future__ import annotations

import argparse
import os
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


def _process_seconds(env_engine: str, repeat: int) -> float:
    cmd = [sys.executable, "-m", "degcli", "cycle", "run", str(EXAMPLE), "--no-plot"]
    env = {**os.environ, "DEG_ENGINE": env_engine}
    subprocess.run(cmd, env=env, capture_output=True, check=True)  # a warm file cache
    return _timed(lambda: subprocess.run(cmd, env=env, capture_output=True, check=True), repeat)[0]


def _startup() -> tuple[float, float]:
    """(import numba, the first call of the cached kernels: one leg stepped) in a fresh process [s]."""
    code = ("import time; t0 = time.perf_counter(); import numba; t1 = time.perf_counter(); "
            "import numpy as np; from degcli.core import compiled; "
            "E = np.empty((1, 5, 1, 1)); ends = np.empty((2, 1, 1)); de = np.empty((1, 1)); "
            "t2 = time.perf_counter(); "
            "compiled.flow(np.zeros((1, 5, 1)), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)), np.full(1, 0.1), True, E, ends, de, np.empty((1, 5, 1)), np.empty((1, 5, 1))); "
            "compiled.paired_flow(np.zeros((1, 5, 1)), np.zeros((1, 5, 1)), np.ones((1, 1)), np.zeros((1, 2)), "
            "np.full(1, 0.1), np.empty((1, 5, 1, 2)), np.empty((2, 1, 2))); "
            "compiled.leak(np.ones((1, 5, 1)), np.ones(1), np.ones(1), np.ones(1), np.ones(1), np.full(1, 0.1), "
            "np.empty((1, 5, 1)), np.empty((2, 1))); "
            "print(t1 - t0, time.perf_counter() - t2)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), float(out[1])


def main(argv=None):
    import degcli as deg
    from degcli.sweeps import make_axis, stream_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", type=int, default=2048, help="designs of the streamed sweep in time")
    ap.add_argument("--repeat", type=int, default=5, help="runs of the one design and of the process (median)")
    ap.add_argument("--skip-optimize", action="store_true", help="leave out the optimisation (the longest part)")
    args = ap.parse_args(argv)

    design = deg.load(EXAMPLE)
    with deg.using_engine("compiled"):
        deg.run_cycle(design)  # the kernels loaded (or compiled) before any timing
    one, opt, rate = {}, {}, {}
    for name in ("numpy", "compiled"):
        with deg.using_engine(name):
            deg.run_cycle(design)
            one[name], run = _timed(lambda: deg.run_cycle(design), args.repeat if name == "numpy" else 4 * args.repeat)
            print(f"one design in time ({name}): {one[name] * 1e3:.2f} ms, harvested {run.harvested_J!r} J")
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

    proc = {name: _process_seconds(name, args.repeat) for name in ("numpy", "compiled")}
    print(f"bench_engine_process: numpy_s={proc['numpy']:.2f} compiled_s={proc['compiled']:.2f} "
          f"ratio={proc['numpy'] / proc['compiled']:.2f}")
    import_s, first_s = _startup()
    print(f"bench_engine_startup: import_numba_s={import_s:.3f} first_call_s={first_s:.3f}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())

"""Benchmark of the start-up cost: CPU time of `deg cycle run --no-plot` and of `deg --help`.

Each command runs in a fresh interpreter, 5 times; the median CPU time (user + system of the child)
is printed, with the share of it that is spent importing (``python -X importtime``, the largest
imports listed). Ends with one line:

    bench_start: cycle_run_cpu_s=<s> help_cpu_s=<s> (limits 0.4 and 0.2)

Usage: python scripts/bench_start.py [--runs N]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys


def cpu_seconds(args) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "degcli", *args], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, env={**os.environ, "COLUMNS": "120"})
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def top_imports(args, n=6):
    res = subprocess.run([sys.executable, "-X", "importtime", "-m", "degcli", *args], capture_output=True, text=True)
    rows = []
    for line in res.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cumulative, name = line.split("|")
        if name.startswith("  "):  # nested under another import: counted in its parent
            continue
        try:
            rows.append((int(cumulative), name.strip()))
        except ValueError:
            continue
    return sorted(rows, reverse=True)[:n]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args(argv)
    cpu_seconds(["cycle", "run", "--no-plot"])  # warm: bytecode and the unit registry's cache
    results = {}
    for label, cmd in (("cycle_run", ["cycle", "run", "--no-plot"]), ("help", ["--help"])):
        times = [cpu_seconds(cmd) for _ in range(args.runs)]
        results[label] = statistics.median(times)
        print(f"deg {' '.join(cmd)}: median CPU {results[label]:.3f} s over {args.runs} runs "
              f"(min {min(times):.3f}, max {max(times):.3f})")
        for us, name in top_imports(cmd):
            print(f"    import {name}: {us / 1e6:.3f} s")
    try:
        import importlib.util

        dask = importlib.util.find_spec("dask") is not None
    except ValueError:
        dask = False
    print(f"dask installed: {dask}")
    print(f"bench_start: cycle_run_cpu_s={results['cycle_run']:.3f} help_cpu_s={results['help']:.3f} "
          "(limits 0.4 and 0.2)")


if __name__ == "__main__":
    main()

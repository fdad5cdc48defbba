"""Benchmark of the start-up cost: CPU time of `deg cycle run --no-plot` and of `deg --help`.

Each command runs in a fresh interpreter (this one, so run the script with the Python whose
environment you want measured); the median CPU time (user + system of the child) over N runs is
printed, with the largest imports (``python -X importtime``) and whether a start imported pint,
scipy, dask, matplotlib or pandas. Bytecode is written by a warm-up run first, as an installed
package has it, even if PYTHONDONTWRITEBYTECODE is set in this shell.

With ``--baseline REV`` the same commands also run from a git worktree of REV (for instance the
commit before the start-up work, 6ea6c21), interleaved with the current code, so both see the same
machine load; the ratio current/baseline is printed. Ends with one line:

    bench_start: cycle_run_cpu_s=<s> help_cpu_s=<s> [baseline_cycle_run_cpu_s=<s> ratio=<r>] (limits 0.4 and 0.2)

Usage: python scripts/bench_start.py [--runs N] [--baseline REV]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import resource
import statistics
import subprocess
import sys

from benchlib import REPO, remove_worktree, worktree

HEAVY = ("pint", "scipy", "dask", "matplotlib", "pandas", "pyarrow", "xarray")
COMMANDS = (("cycle_run", ["cycle", "run", "--no-plot"]), ("help", ["--help"]))


def child_env():
    env = {**os.environ, "COLUMNS": "120"}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def cpu_seconds(args, cwd) -> float:
    """CPU seconds of one `python -m degcli ARGS` run from the checkout CWD (its degcli comes first on sys.path)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "degcli", *args], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, env=child_env(), cwd=cwd)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def imports(args, cwd):
    """(the largest top-level imports as (microseconds, name), the heavy packages imported)."""
    res = subprocess.run([sys.executable, "-X", "importtime", "-m", "degcli", *args], capture_output=True,
                         text=True, env=child_env(), cwd=cwd)
    rows, heavy = [], set()
    for line in res.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cumulative, name = line.split("|")
        if name.strip().split(".")[0] in HEAVY:
            heavy.add(name.strip().split(".")[0])
        if name.startswith("  "):  # nested under another import: counted in its parent
            continue
        try:
            rows.append((int(cumulative), name.strip()))
        except ValueError:
            continue
    return sorted(rows, reverse=True), sorted(heavy)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--baseline", metavar="REV", help="also time the commit REV (from a git worktree), interleaved")
    args = ap.parse_args(argv)
    checkouts = {"current": REPO}
    if args.baseline:
        checkouts["baseline"] = worktree(args.baseline, "bench_start")
    try:
        for cwd in checkouts.values():
            cpu_seconds(["cycle", "run", "--no-plot"], cwd)  # warm: bytecode and the unit cache
        times = {(who, label): [] for who in checkouts for label, _ in COMMANDS}
        for _ in range(args.runs):
            for label, cmd in COMMANDS:
                for who, cwd in checkouts.items():
                    times[who, label].append(cpu_seconds(cmd, cwd))
        median = {key: statistics.median(t) for key, t in times.items()}
        for (who, label), t in times.items():
            cmd = dict(COMMANDS)[label]
            print(f"{who}: deg {' '.join(cmd)}: median CPU {median[who, label]:.3f} s over {args.runs} runs "
                  f"(min {min(t):.3f}, max {max(t):.3f})")
            rows, heavy = imports(cmd, checkouts[who])
            for us, name in rows[:5]:
                print(f"    import {name}: {us / 1e6:.3f} s")
            print(f"    imports of {', '.join(HEAVY)}: {', '.join(heavy) or 'none'}")
    finally:
        if "baseline" in checkouts:
            remove_worktree(checkouts["baseline"])
    print(f"python: {sys.executable}; dask installed: {importlib.util.find_spec('dask') is not None}")
    line = f"bench_start: cycle_run_cpu_s={median['current', 'cycle_run']:.3f} help_cpu_s={median['current', 'help']:.3f}"
    if args.baseline:
        ratio = median["current", "cycle_run"] / median["baseline", "cycle_run"]
        line += f" baseline_cycle_run_cpu_s={median['baseline', 'cycle_run']:.3f} ratio={ratio:.3f}"
    print(line + " (limits 0.4 and 0.2)")


if __name__ == "__main__":
    main()

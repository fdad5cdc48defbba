"""Benchmark of the pressure-driven generators: the same (lambda_m, phi_in) sweep of the seed's film as a
flat sheet and as an inflated diaphragm (configs/diaphragm.toml), each in a fresh interpreter, interleaved,
the median over ``--runs`` runs. Both sweep the stretches above the diaphragm's prestretch, with the
diaphragm under stretch control (the volume held) so that both run the same cycle and limits; the
diaphragm adds its port (pressure, volume) to the work. Ends with one line:

    bench_ports: sheet=<designs/s> diaphragm=<designs/s> ratio=<diaphragm/sheet>   (target: ratio >= 0.8)

Usage: python scripts/bench_ports.py [--steps N] [--runs R]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys

from benchlib import REPO

CHILD = """
import sys, time
from degcli.design import Design
from degcli.sweeps import make_axis, run_sweep
steps, kind = int(sys.argv[1]), sys.argv[2]
design = Design.load("configs/diaphragm.toml").replace(mechanical_control="stretch")
if kind == "sheet":
    import math
    m, _ = design.batch()
    side = float(math.sqrt(float(m.port.reference_area_m2[0])))
    data = dict(design._data, geometry={"L1": side, "L2": side, "L3": design.config.geometry.L3})
    data["cycle"] = dict(data["cycle"], lambda_min=design.config.cycle.lambda_min, mechanical_control="stretch")
    design = Design.from_dict(data, "sheet")
axes = [make_axis(design, "lambda_m", 2.1, 2.6, steps=steps), make_axis(design, "phi_in", "0.2 kV", "4 kV", steps=steps)]
run_sweep(design, [make_axis(design, "lambda_m", 2.1, 2.6, steps=4), make_axis(design, "phi_in", steps=4)])  # warm
t0 = time.perf_counter()
cols = run_sweep(design, axes)
print(time.perf_counter() - t0, float(cols["energy_J.harvested"].sum()))
"""


def run(steps: int, kind: str) -> tuple[float, float]:
    res = subprocess.run([sys.executable, "-c", CHILD, str(steps), kind], cwd=REPO, capture_output=True, text=True,
                         check=True)
    seconds, total = res.stdout.split()
    return float(seconds), float(total)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="grid points per axis (N x N designs)")
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args(argv)
    times, totals = {"sheet": [], "diaphragm": []}, {}
    for _ in range(args.runs):
        for kind in times:
            t, total = run(args.steps, kind)
            times[kind].append(t)
            totals[kind] = total
    n = args.steps**2
    rate = {k: n / statistics.median(t) for k, t in times.items()}
    for k, t in times.items():
        print(f"{k}: {n} designs, median {statistics.median(t):.3f} s over {args.runs} runs (min {min(t):.3f}, "
              f"max {max(t):.3f}): {rate[k]:.0f} designs/s; total harvest {totals[k]:.12g} J")
    print(f"bench_ports: sheet={rate['sheet']:.0f} diaphragm={rate['diaphragm']:.0f} "
          f"ratio={rate['diaphragm'] / rate['sheet']:.3f}")


if __name__ == "__main__":
    main()

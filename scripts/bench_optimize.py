"""Benchmark of `deg optimize` on the seed config, against the envelope and a brute-force sweep.

1. --vary phi_in at lambda_m = 4: the fraction of the envelope (Koh et al. 2011) the optimum reaches.
2. --vary phi_in --vary lambda_m=1.5..5: the optimum against the best design of an N x N sweep over the
   same box (the batch engine, in the same process), and the two times as a ratio.
3. The envelope of the seed film against brute-force quadrature of its allowable region.

Ends with one line:

    bench_optimize: phi_in_fraction=<x> opt_J=<J> sweep_J=<J> rel_gain=<x> opt_s=<s> sweep_s=<s> speedup=<x>

With --in-time, the same two searches for the average power of the example cycle run in time
(configs/vhb4910_viscoelastic.toml, lambda_m = 3..5), against a sweep of --in-time-steps points per
axis; one more line:

    bench_optimize_in_time: one_W=<W> one_s=<s> opt_W=<W> sweep_W=<W> rel_gain=<x> opt_s=<s> sweep_s=<s>
        curved_W=<W> curved_s=<s>

(the last: constant charge from lambda_min = 2 over phi_in and lambda_m, a tension limit that curves
across the axes)

Usage: python scripts/bench_optimize.py [--steps N] [--seed S] [--in-time [--in-time-steps N]]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from degcli.design import Design
from degcli.optimization import Problem, optimize, parse_variable
from degcli.sweeps import best_index, make_axis, run_sweep

EXAMPLE_IN_TIME = Path(__file__).resolve().parents[1] / "configs" / "vhb4910_viscoelastic.toml"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000, help="sweep points per axis (N x N designs)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--in-time", action="store_true", help="also the power of a cycle run in time")
    ap.add_argument("--in-time-steps", type=int, default=40, help="sweep points per axis of --in-time")
    args = ap.parse_args(argv)
    design = Design.load()

    one = optimize(Problem(design, [parse_variable(design, "phi_in")]), seed=args.seed)
    print(f"1-D: phi_in = {one.best['cycle.phi_in']:.6g} V harvests {one.objective:.7g} J = "
          f"{one.fraction_of_envelope:.6%} of the envelope ({one.run.result.envelope_J[0]:.7g} J), "
          f"within limits: {one.feasible}; {one.evaluations} designs in {one.seconds:.2f} s")

    variables = [parse_variable(design, "phi_in"), parse_variable(design, "lambda_m=1.5..5")]
    t0 = time.perf_counter()
    two = optimize(Problem(design, variables), seed=args.seed)
    t_opt = time.perf_counter() - t0
    print(f"2-D: phi_in = {two.best['cycle.phi_in']:.6g} V, lambda_m = {two.best['cycle.lambda_m']:.6g} harvests "
          f"{two.objective:.8g} J ({two.fraction_of_envelope:.6%} of its envelope); binding: {', '.join(two.binding)}; "
          f"{two.evaluations} designs, {two.generations} generations, {t_opt:.2f} s")

    axes = [make_axis(design, "phi_in", variables[0].lower, variables[0].upper, steps=args.steps),
            make_axis(design, "lambda_m", 1.5, 5.0, steps=args.steps)]
    t0 = time.perf_counter()
    cols = run_sweep(design, axes)
    t_sweep = time.perf_counter() - t0
    b = best_index(cols)
    sweep_J = float(cols["energy_J.harvested"][b])
    print(f"sweep {args.steps} x {args.steps}: best phi_in = {cols['cycle.phi_in'][b]:.6g} V, lambda_m = "
          f"{cols['cycle.lambda_m'][b]:.6g} harvests {sweep_J:.8g} J in {t_sweep:.2f} s")
    gain = (two.objective - sweep_J) / sweep_J

    from degcli.core.envelope import envelope_energy_J

    membrane, spec = design.batch()
    lam = np.linspace(1.0, 4.0, 200001)
    s_mech = membrane.material.stress(lam[:, None])[:, 0]
    eps = float(membrane.permittivity_F_per_m[0])
    # tension binds along the whole edge for this film: the area is the integral of s_mech, by quadrature
    quad = float(membrane.volume_m3[0]) * np.trapezoid(2 * s_mech, lam)
    env = float(envelope_energy_J(membrane, spec)[0])
    print(f"envelope 1 -> 4: {env:.10g} J; quadrature of the region {quad:.10g} J; rel diff {abs(env - quad) / quad:.2e}"
          f" (eps = {eps:.4g} F/m)")
    print(f"bench_optimize: phi_in_fraction={one.fraction_of_envelope:.6f} opt_J={two.objective:.8g} "
          f"sweep_J={sweep_J:.8g} rel_gain={gain:.2e} opt_s={t_opt:.2f} sweep_s={t_sweep:.2f} "
          f"speedup={t_sweep / t_opt:.1f}")
    if args.in_time:
        in_time(args.in_time_steps, args.seed)


def in_time(steps: int, seed: int):
    design = Design.load(EXAMPLE_IN_TIME)
    one = optimize(Problem(design, [parse_variable(design, "phi_in")], "power"), seed=seed)
    print(f"in time, 1-D: phi_in = {one.best['cycle.phi_in']:.6g} V gives {one.objective:.7g} W at "
          f"{one.run.result.frequency_Hz[0]:g} Hz, within limits: {one.feasible}; {one.evaluations} designs in "
          f"{one.seconds:.2f} s")
    variables = [parse_variable(design, "phi_in"), parse_variable(design, "lambda_m=3..5")]
    two = optimize(Problem(design, variables, "power"), seed=seed)
    print(f"in time, 2-D: phi_in = {two.best['cycle.phi_in']:.6g} V, lambda_m = {two.best['cycle.lambda_m']:.6g} "
          f"gives {two.objective:.7g} W; binding: {', '.join(two.binding)}; {two.evaluations} designs, "
          f"{two.seconds:.2f} s")
    axes = [make_axis(design, "phi_in", variables[0].lower, variables[0].upper, steps=steps),
            make_axis(design, "lambda_m", 3.0, 5.0, steps=steps)]
    t0 = time.perf_counter()
    cols = run_sweep(design, axes)
    t_sweep = time.perf_counter() - t0
    b = best_index(cols, "power_W")
    if b is None:
        raise SystemExit("bench_optimize: no design of the in-time sweep is within limits")
    sweep_W = float(cols["power_W"][b])
    print(f"in time, sweep {steps} x {steps}: best phi_in = {cols['cycle.phi_in'][b]:.6g} V, lambda_m = "
          f"{cols['cycle.lambda_m'][b]:.6g} gives {sweep_W:.7g} W in {t_sweep:.2f} s")
    # a limit that curves across the axes: constant charge from a prestretch, tension binding along phi_in(lambda_m)
    cc = design.replace(shape="constant_charge", lambda_min=2.0)
    curved = optimize(Problem(cc, [parse_variable(cc, "phi_in"), parse_variable(cc, "lambda_m=2.5..8")], "power"),
                      seed=seed)
    print(f"in time, constant charge from lambda_min = 2: phi_in = {curved.best['cycle.phi_in']:.6g} V, lambda_m = "
          f"{curved.best['cycle.lambda_m']:.6g} gives {curved.objective:.7g} W; binding: {', '.join(curved.binding)}; "
          f"{curved.evaluations} designs, {curved.seconds:.2f} s")
    print(f"bench_optimize_in_time: one_W={one.objective:.7g} one_s={one.seconds:.2f} opt_W={two.objective:.7g} "
          f"sweep_W={sweep_W:.7g} rel_gain={(two.objective - sweep_W) / sweep_W:.2e} opt_s={two.seconds:.2f} "
          f"sweep_s={t_sweep:.2f} curved_W={curved.objective:.7g} curved_s={curved.seconds:.2f}")


if __name__ == "__main__":
    main()

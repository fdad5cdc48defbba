"""Benchmark of cycles run in time: a frequency sweep of the seed design with viscoelastic branches and
leakage, each design to its periodic steady state, against a loop of scipy's solve_ivp.

The sweep: the seed's cycle (lambda 1 -> 4, 1 kV) on the preset vhb4910_viscoelastic (three branches,
leakage), N frequencies log-spaced from 0.01 to 10 Hz, on the batch engine (all designs stepping
together). The baseline: :func:`solve_ivp_cycle`, one cycle per design by solve_ivp (Radau, rtol 1e-10)
from the engine's own steady state, in a Python loop over a sample of the same designs, in the same
process. The batch runs once untimed first: the compiled engine's start-up (``scripts/bench_engine.py``
reports it) is not the engine's speed. Each design's steady state costs the engine several cycles; the baseline is timed per cycle,
so the ratio printed is per design-cycle and flatters the baseline (it is given the steady state).

Ends with one line:

    bench_rate: designs=<n> seconds=<s> per_design_cycle_ms=<ms> solve_ivp_per_cycle_ms=<ms> speedup=<x> max_rel_diff=<x> max_residual=<x>

With --sweep N, also a streamed sweep (``sweeps.stream_sweep``) of N values of phi_in on the example
configs/vhb4910_viscoelastic.toml as it runs by default (chunks of core.batch.RATE_CHUNK on a process per core),
against the same chunks on one thread (the earlier default), in the same process; one more line:

    bench_rate_sweep: designs=<n> rate=<designs/s> one_thread=<designs/s> ratio=<x>

Usage: python scripts/bench_rate.py [--designs N] [--loop M] [--sweep N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def solve_ivp_cycle(membrane, spec, e0, rtol: float = 1e-11):
    """One seed cycle in time by scipy's solve_ivp (Radau), written apart from ``core.rate``: the branches,
    the leaking charge and the energies as one ODE system, the open circuit's end an event, then the
    edge D^2 = min(tension, breakdown curves) followed to the end. One design (batches of one); e0: ln of
    the viscous stretches at a. Returns harvested and viscous energy [J], the stretch at d', ln xi at the
    end."""
    from scipy.integrate import solve_ivp

    def one(x):
        return float(np.ravel(x)[0])

    m, s = membrane, spec.broadcast(1)
    eps, V0, L3 = one(m.permittivity_F_per_m), one(m.volume_m3), one(m.L3_m)
    f = one(s.frequency_Hz)
    T, t_s = 1.0 / f, one(s.stretch_fraction) / f
    la, lb = one(s.lambda_min), one(s.lambda_m)
    G_, tau = np.ravel(m.branches.shear_moduli_Pa), np.ravel(m.branches.relaxation_times_s)
    sig0, Ec = one(m.leakage.sigma_0_S_per_m), one(m.leakage.field_scale_V_per_m)

    def lam_of(t, up):
        if up:
            return la + (lb - la) * t / t_s, (lb - la) / t_s
        return lb - (lb - la) * (t - t_s) / (T - t_s), -(lb - la) / (T - t_s)

    def s_branch(lam, e):
        x = lam * np.exp(-e)
        return float(np.sum(G_ * (x - x**-5) * np.exp(-e)))

    def s_eq(lam):
        return float(m.material.stress(np.array([lam]))[0])

    def edge_sq(lam, e):
        eb = float(m.breakdown.field(np.array([lam]))[0])
        return min(eps * lam**5 * (s_eq(lam) + s_branch(lam, e)), (eps * lam**2 * eb) ** 2)

    def rhs(t, y, mode):  # y = e (3), D, mechanical, viscous, leakage, electrical flow (per volume)
        lam, ld = lam_of(t, mode == "up")
        e = y[:3]
        x = lam * np.exp(-e)
        de = (x**2 - x**-4) / (6 * tau)
        D = y[3] if mode in ("up", "held") else np.sqrt(max(edge_sq(lam, e), 0.0))
        E = D / (eps * lam**2)
        sig = sig0 * np.exp(abs(E) / Ec)
        dD = -sig * D / eps if mode == "held" else 0.0
        stress = s_eq(lam) + s_branch(lam, e) - D**2 / (eps * lam**5)
        visc = float(np.sum(G_ * (x**2 - x**-4) ** 2 / (3 * tau)))
        return [*de, dD, 2 * stress * ld, visc, sig * E**2, 2 * D**2 / (eps * lam**5) * ld]

    opts = dict(method="Radau", rtol=rtol, atol=1e-13)
    up = solve_ivp(rhs, (0, t_s), [*e0, 0.0, 0.0, 0.0, 0.0, 0.0], args=("up",), **opts)
    D_m = eps * lb**4 * one(s.phi_in_V) / L3
    y = up.y[:, -1].copy()
    y[3] = D_m

    def event(t, y, mode):
        return edge_sq(lam_of(t, False)[0], y[:3]) - y[3] ** 2

    event.terminal, event.direction = True, -1
    held = solve_ivp(rhs, (t_s, T), y, args=("held",), events=event, **opts)
    t_d, y = held.t[-1], held.y[:, -1].copy()
    D_d, lam_d = y[3], lam_of(t_d, False)[0]
    edge = solve_ivp(rhs, (t_d, T), y, args=("edge",), **opts)
    on_edge = edge.y[:, -1] - held.y[:, -1]  # what the edge leg added; the open circuit draws no current
    elec = D_m**2 / (2 * eps * lb**4) - D_d**2 / (2 * eps * lam_d**4) + on_edge[7] + on_edge[6]
    return {"harvested": -V0 * elec, "viscous": V0 * edge.y[5, -1], "d_prime": lam_d, "end_log_xi": edge.y[:3, -1]}


def main(argv=None):
    from dataclasses import replace

    from degcli.core.cycles import run_cycle
    from degcli.design import Design

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=200, help="frequencies of the sweep")
    ap.add_argument("--loop", type=int, default=6, help="designs the solve_ivp loop runs")
    ap.add_argument("--sweep", type=int, default=0, help="also a streamed sweep of this many designs")
    args = ap.parse_args(argv)

    base = Design.load()
    data = {**base._data, "material": {"preset": "vhb4910_viscoelastic"},
            "cycle": {**base._data["cycle"], "timing": {"frequency": "1 Hz"}}}
    design = Design.from_dict(data, "seed_viscoelastic")
    n = args.designs
    membrane, spec = design.batch(n)
    spec = replace(spec, frequency_Hz=np.geomspace(0.01, 10.0, n))

    run_cycle(membrane, spec, design.shape)  # once untimed: the compiled engine's start-up is not its speed
    t0 = time.perf_counter()
    result = run_cycle(membrane, spec, design.shape)
    seconds = time.perf_counter() - t0
    cycles = n * (int(result.steady_iterations[0]) + 1)  # the Newton cycles, then the steady one
    per_cycle_ms = 1e3 * seconds / cycles

    sample = np.unique(np.linspace(0, n - 1, min(args.loop, n)).round().astype(int))
    t0 = time.perf_counter()
    refs = [solve_ivp_cycle(membrane.take(np.array([i])), spec.take(np.array([i])), result.start_log_xi[i])
            for i in sample]
    loop_s = time.perf_counter() - t0
    loop_ms = 1e3 * loop_s / sample.size
    rel = max(abs(float(result.harvested_J[i]) / r["harvested"] - 1) for i, r in zip(sample, refs))
    resid = float(np.max(np.abs(result.balance_residual)))
    print(f"{n} frequencies 0.01..10 Hz, seed cycle, 3 branches + leakage, to the periodic steady state: "
          f"{seconds:.2f} s ({int(result.steady_iterations[0])} Newton cycles + the steady one per design), "
          f"{per_cycle_ms:.3f} ms per design-cycle")
    print(f"solve_ivp loop, {sample.size} designs, one cycle each from the engine's steady state: {loop_s:.2f} s, "
          f"{loop_ms:.1f} ms per design-cycle; harvest agrees to {rel:.2e} (relative)")
    from degcli.core.verdict import verdict

    ok = verdict(result).within_limits
    best = int(np.nanargmax(result.power_W))
    print(f"most power {result.power_W[best] * 1e3:.4g} mW at {result.frequency_Hz[best]:.4g} Hz; {int(ok.sum())} of {n} "
          f"designs within limits (from lambda = 1 the film goes slack on the way back: "
          f"{int(result.slack_without_charge.sum())}); worst balance residual {resid:.2e}")
    print(f"bench_rate: designs={n} seconds={seconds:.3f} per_design_cycle_ms={per_cycle_ms:.4f} "
          f"solve_ivp_per_cycle_ms={loop_ms:.2f} speedup={loop_ms / per_cycle_ms:.1f} max_rel_diff={rel:.3g} "
          f"max_residual={resid:.3g}")
    if args.sweep:
        sweep(args.sweep)
    return 0


def sweep(n: int):
    from pathlib import Path

    from degcli.design import Design
    from degcli.sweeps import make_axis, stream_sweep

    design = Design.load(Path(__file__).resolve().parents[1] / "configs" / "vhb4910_viscoelastic.toml")
    axes = [make_axis(design, "phi_in", "1 kV", "5.9 kV", steps=n)]
    rates = {}
    for label, kw in (("default", {}), ("one thread", {"workers": 1})):
        t0 = time.perf_counter()
        stream_sweep(design, axes, **kw)
        rates[label] = n / (time.perf_counter() - t0)
        print(f"streamed sweep of {n} phi_in values in time, {label}: {rates[label]:.0f} designs/s")
    print(f"bench_rate_sweep: designs={n} rate={rates['default']:.0f} one_thread={rates['one thread']:.0f} "
          f"ratio={rates['default'] / rates['one thread']:.2f}")


if __name__ == "__main__":
    raise SystemExit(main())

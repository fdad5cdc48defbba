"""Cycles run in time: viscoelastic branches and leakage (MODEL.md section 7)."""

from __future__ import annotations

import functools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import degcli as deg
from degcli.cli.main import app
from degcli.core import rate
from degcli.core.cycles import SeedCycle, run_cycle
from degcli.core.cycles.in_time import InTime, in_time_form
from degcli.core.integrate import quadrature, sdirk_step
from degcli.core.materials import Hyperelastic
from degcli.core.viscoelastic import Branches, Leakage
from degcli.design import Design

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "configs" / "vhb4910_viscoelastic.toml"

RateSeedCycle = in_time_form(SeedCycle)


@functools.lru_cache(maxsize=1)
def example_run():
    """The example's cycle through the API, computed once for the tests that only read it."""
    return deg.run_cycle(deg.load(EXAMPLE))


runner = CliRunner()

G = np.array([26.06e3, 26.53e3, 10.83e3])
TAU = np.array([0.6074, 6.56, 61.25])


def seed_in_time(n=1, frequency=1.0, branches=(G, TAU), leakage=(3.23e-14, 40e6), **spec_changes):
    membrane, spec = Design.load().batch(n)
    b = None if branches is None else Branches(*branches)
    lk = None if leakage is None else Leakage(*leakage)
    return replace(membrane, branches=b, leakage=lk), replace(spec, frequency_Hz=frequency, **spec_changes)


# --- the integrator and the physics of a branch -------------------------------------------------


def test_sdirk_is_of_order_four():
    """y' = cos t - y^2 against a tight reference: the error falls 16-fold per halving."""
    from scipy.integrate import solve_ivp

    ref = solve_ivp(lambda t, y: [np.cos(t) - y[0] ** 2, y[0]], (0, 2), [0.5, 0.0], rtol=1e-13, atol=1e-14).y[:, -1]
    errors = []
    for M in (10, 20, 40):
        y, t, dt, q = np.array([0.5]), np.zeros(1), np.full(1, 2.0 / M), 0.0
        for _ in range(M):
            (y,), stages, _ = sdirk_step([lambda t: (lambda y: (np.cos(t) - y * y, -2 * y))], [y], t, dt)
            q = q + quadrature(stages, lambda tt, yy: (yy,), dt)[0]
            t = t + dt
        errors.append(abs(y[0] - ref[0]) + abs(q[0] - ref[1]))
    assert errors[0] / errors[1] > 12 and errors[1] / errors[2] > 12


@settings(max_examples=60, deadline=None)
@given(lam=st.floats(0.5, 6.0), xi=st.floats(0.3, 6.0), g=st.floats(1.0, 1e6), tau=st.floats(1e-3, 1e4))
def test_branch_stress_and_dissipation_are_derivatives_of_its_energy(lam, xi, g, tau):
    b = Branches([g], [tau])
    e = np.array([[np.log(xi)]])
    lam_a = np.array([lam])
    h = 1e-6 * lam
    dW = (b.strain_energy(lam_a + h, e) - b.strain_energy(lam_a - h, e)) / (2 * h)
    assert b.stress(lam_a, e) == pytest.approx(0.5 * dW, rel=1e-6, abs=1e-9 * g)
    # dissipation = -dW/de * de/dt >= 0
    k = 1e-6
    dWde = (b.strain_energy(lam_a, e + k) - b.strain_energy(lam_a, e - k)) / (2 * k)
    rate_e, drate = b.flow_rate(lam_a, e)
    assert b.dissipation_rate(lam_a, e) == pytest.approx(-dWde * rate_e[:, 0], rel=1e-5, abs=1e-9 * g / tau)
    assert b.dissipation_rate(lam_a, e) >= 0
    fd = (b.flow_rate(lam_a, e + k)[0] - b.flow_rate(lam_a, e - k)[0]) / (2 * k)
    assert drate == pytest.approx(fd, rel=1e-5, abs=1e-12 / tau)
    dl = (b.stress(lam_a + h, e) - b.stress(lam_a - h, e)) / (2 * h)
    assert b.stress_derivative(lam_a, e) == pytest.approx(dl, rel=1e-5, abs=1e-9 * g)


@settings(max_examples=40, deadline=None)
@given(E=st.floats(-5e8, 5e8), lam=st.floats(1.0, 5.0))
def test_leakage_dissipates_and_drains_the_charge(E, lam):
    lk = Leakage(3.23e-14, 40e6)
    eps = 4.832e-11
    D = np.array([E * eps * lam**2])
    rate_D, drate = lk.displacement_rate(np.array([lam]) ** 2, D, eps)  # by the areal stretch lam^2
    assert lk.dissipation_rate(np.array([E]))[0] >= 0
    assert rate_D[0] * D[0] <= 0  # charge leaks away, never builds up
    # dD/dt = -j lam^2, with j = sigma(E) E
    assert rate_D[0] == pytest.approx(-lk.current_density(np.array([E]))[0] * lam**2, rel=1e-12, abs=1e-300)
    h = 1e-7 * max(abs(D[0]), 1e-9)
    fd = (lk.displacement_rate(np.array([lam]) ** 2, D + h, eps)[0]
          - lk.displacement_rate(np.array([lam]) ** 2, D - h, eps)[0]) / (2 * h)
    assert drate[0] == pytest.approx(fd[0], rel=1e-5)


def test_small_amplitude_mechanical_cycle_matches_the_closed_form_maxwell_hysteresis():
    """No charge, stretch 1 -> 1 + a -> 1 linear in time: each branch is a linear Maxwell element of
    modulus 12 G (equal-biaxial) at small strains; its steady-state dissipation per cycle has a closed
    form."""
    a, f, frac = 1e-3, 0.3, 0.4
    n = 1
    spec = replace(Design.load().batch(1)[1], lambda_min=np.array([1.0]), lambda_m=np.array([1.0 + a]),
                   frequency_Hz=np.array([f]), stretch_fraction=np.array([frac])).broadcast(n)
    membrane = Design.load().batch(1)[0]
    b = rate.branches_of(replace(membrane, branches=Branches(G, TAU)), n)
    ramps = rate.cycle_ramps(spec, n)
    steady = rate.periodic_steady_state(b, ramps, np.zeros((n, 3)))
    assert steady.found.all()
    s1, w1 = rate.run_stretch(membrane, b, ramps[0], steady.e, 400)
    T = 1.0 / f
    s2, w2 = rate.run_held(membrane, b, None, ramps[1], s1.e_end, np.zeros(n), frac * T, np.array([T]), 400)
    dissipated = float(w1.viscous[0] + w2.viscous[0])
    mechanical = float(w1.mechanical[0] + w2.mechanical[0])

    def maxwell(g, tau):  # delta' = eps' - delta / tau, eps' = +r then -r'
        eps = np.log1p(a)  # the log strain the branch sees
        t1, t2 = frac * T, (1 - frac) * T
        r1, r2 = eps / t1, -eps / t2
        # delta(t1) = r1 tau + (d0 - r1 tau) e1, delta(T) = r2 tau + (delta(t1) - r2 tau) e2 = d0
        e1, e2 = np.exp(-t1 / tau), np.exp(-t2 / tau)
        d0 = (r2 * tau * (1 - e2) + e2 * r1 * tau * (1 - e1)) / (1 - e1 * e2)
        d1 = r1 * tau + (d0 - r1 * tau) * e1

        def integral(A, B, t):  # of (A + B e^(-s/tau))^2 over [0, t]
            return A * A * t + 2 * A * B * tau * (1 - np.exp(-t / tau)) + B * B * tau / 2 * (1 - np.exp(-2 * t / tau))

        sq = integral(r1 * tau, d0 - r1 * tau, t1) + integral(r2 * tau, d1 - r2 * tau, t2)
        return 12.0 * g * sq / tau

    expected = sum(maxwell(g, t) for g, t in zip(G, TAU))
    assert dissipated == pytest.approx(expected, rel=3e-3)
    assert mechanical == pytest.approx(dissipated, rel=1e-6)  # steady state: every joule of work is lost


# --- the cycle in time -----------------------------------------------------------------------


def test_no_dissipation_is_the_elastic_engine_exactly():
    membrane, spec = seed_in_time(branches=None, leakage=None)
    result = run_cycle(membrane, spec)
    assert type(result) is SeedCycle  # no block: the elastic engine itself
    elastic = run_cycle(*Design.load().batch())
    assert result.harvested_J == pytest.approx(elastic.harvested_J, rel=1e-15)
    # blocks with nothing in them: the same cycle, to 1e-12
    for f in (0.3,):
        membrane, spec = seed_in_time(frequency=f, branches=(np.zeros(3), TAU), leakage=(0.0, 40e6))
        r = run_cycle(membrane, spec)
        assert isinstance(r, RateSeedCycle)
        for k, v in elastic.energy_items().items():
            assert r.energy_items()[k][1] == pytest.approx(v[1], rel=1e-12), k
        for key in ("a", "b", "c", "d_prime"):
            assert r.stretch[key] == pytest.approx(elastic.stretch[key], rel=1e-12)
            assert r.displacement[key] == pytest.approx(elastic.displacement[key], rel=1e-12)
        assert r.viscous_J == 0 and r.leakage_J == 0
        from degcli.core.analysis import analyse_limits
        from degcli.present.report import limits_document

        a, b = limits_document(analyse_limits(elastic), "x"), limits_document(analyse_limits(r), "x")
        assert a["states"] == b["states"] and a["legs"] == b["legs"] and a["violations"] == b["violations"]


def test_no_dissipation_from_the_command_line_equals_the_elastic_documents(tmp_path):
    seed = json.loads(runner.invoke(app, ["cycle", "run", "--json", "--no-plot"]).stdout)
    cfg = (ROOT / "configs" / "vhb4910.toml").read_text() + '\n[cycle.timing]\nfrequency = "2 Hz"\n'
    (tmp_path / "t.toml").write_text(cfg)
    doc = json.loads(runner.invoke(app, ["cycle", "run", str(tmp_path / "t.toml"), "--json", "--no-plot"]).stdout)
    for key in ("states", "legs", "envelope_J", "balance_residual", "violations"):
        assert doc[key] == seed[key], key
    assert {k: doc["energy_J"][k] for k in seed["energy_J"]} == seed["energy_J"]
    assert doc["energy_J"]["dissipated_viscous"] == 0 and doc["efficiency"] == pytest.approx(1.0, rel=1e-12)
    assert doc["power_W"] == pytest.approx(2 * seed["energy_J"]["harvested"], rel=1e-15)


def test_slow_and_fast_limits():
    """Very slow: the elastic cycle of W_eq. The first cycle from a relaxed film, very fast: the elastic
    cycle of W_eq plus the branch springs (a neo-Hookean spring is an Ogden term with alpha = 2)."""
    elastic = run_cycle(*Design.load().batch())
    membrane, spec = seed_in_time(frequency=1e-7, leakage=None)
    slow = run_cycle(membrane, spec)
    assert slow.harvested_J == pytest.approx(elastic.harvested_J, rel=1e-4)
    assert slow.first_cycle.harvested_J == pytest.approx(elastic.harvested_J, rel=1e-4)

    membrane, spec = seed_in_time(frequency=1e5, leakage=None)
    fast = run_cycle(membrane, spec)
    stiff = replace(membrane, branches=None, leakage=None,
                    material=Hyperelastic("ogden", {"mu": np.array([[29.54e3, G.sum()]]),
                                                    "alpha": np.array([[1.615, 2.0]])}))
    reference = SeedCycle.run(stiff, spec)
    assert fast.first_cycle.harvested_J == pytest.approx(reference.harvested_J, rel=1e-4)
    assert fast.first_cycle.stretch["d_prime"] == pytest.approx(reference.stretch["d_prime"], rel=1e-4)
    # at its steady state a fast cycle is not that: the branches sit about a prestrain, and the film,
    # returned to lambda = 1, is slack
    assert abs(fast.harvested_J[0] / reference.harvested_J[0] - 1) > 0.05
    assert fast.slack_without_charge[0] and fast.state_stress_offset_Pa["a"][0] < 0


FREQUENCIES = np.geomspace(0.01, 10.0, 5)


def test_balance_closes_and_dissipation_is_never_negative():
    """Five frequencies of the linear schedule, and cosine legs and a short stretch, in one batch."""
    f = np.concatenate([FREQUENCIES, [0.05, 5.0, 0.05, 5.0]])
    cosine = np.array([False] * FREQUENCIES.size + [True, True, False, False])
    fraction = np.array([0.5] * FREQUENCIES.size + [0.5, 0.5, 0.2, 0.2])
    membrane, spec = seed_in_time(n=f.size, frequency=f, cosine_profile=cosine, stretch_fraction=fraction)
    r = run_cycle(membrane, spec)
    for cyc in (r, r.first_cycle):
        assert np.all(np.abs(cyc.balance_residual) < 1e-6)
        assert np.all(cyc.viscous_J > 0) and np.all(cyc.leakage_J > 0)
    # at every computed state of every leg the dissipation rates are non-negative
    b, lk = rate.branches_of(membrane, f.size), rate.leakage_of(membrane, f.size)
    for s in r.series:
        e_like = np.broadcast_to(r.start_log_xi, (s.lam.shape[0],) + r.start_log_xi.shape)
        assert np.all(b.dissipation_rate(s.lam, e_like) >= 0)
        assert np.all(lk.dissipation_rate(s.D / (4.832e-11 * s.lam**2)) >= 0)
    assert np.all(r.steady_found) and np.all(r.steady_change < 1e-9)
    assert np.all(np.abs(r.stored_change_J) < 1e-6 * r.viscous_J)


@pytest.mark.parametrize("shape", ["constant_charge", "constant_voltage", "constant_field", "envelope"])
def test_every_shape_runs_in_time(shape):
    """Very slow: the elastic engine's cycle of the shape; at 2 Hz: energy lost, the balance closed."""
    from degcli.core.cycles import rate_shapes

    elastic = run_cycle(*Design.load().batch(), shape)
    membrane, spec = seed_in_time(n=2, frequency=np.array([1e-7, 2.0]), leakage=None)
    r = rate_shapes()[shape].run(membrane, spec, steps=80)  # coarser than the default: still closes to 1e-6
    assert r.shape == shape and isinstance(r, InTime)
    assert r.harvested_J[0] == pytest.approx(elastic.harvested_J[0], rel=1e-4)
    assert r.viscous_J[1] > 0 and np.all(np.abs(r.balance_residual) < 1e-6)
    assert [s.key for s in r.states] == ["a", "b", "c", "d"] and r.time_series(1)["time_s"][-1] == pytest.approx(0.5)


def test_the_envelope_in_time_under_force_control_keeps_to_the_instability_limit():
    """Very slow: the elastic envelope under force control (its edge has the instability curve); at 1 Hz,
    prestretched, within every limit (its edge once ignored instability and converted 4.4x the envelope)."""
    from degcli.core.cycles import rate_shapes
    from degcli.core.verdict import verdict

    membrane, spec = Design.load().batch()
    elastic = run_cycle(membrane, replace(spec, force_control=True), "envelope")
    membrane, spec = seed_in_time(n=2, frequency=np.array([1e-7, 1.0]), leakage=None, force_control=True,
                                  lambda_min=np.array([1.0, 2.5]))
    r = rate_shapes()["envelope"].run(membrane, spec, steps=80)
    assert r.harvested_J[0] == pytest.approx(elastic.harvested_J[0], rel=1e-4)
    # (returned to lambda = 1 at any finite rate the film is slack by the branches' lag, 1e-4 Pa here)
    assert verdict(r).within_limits[1] and np.all(np.abs(r.balance_residual) < 1e-6)
    stretch_control = rate_shapes()["envelope"].run(membrane, replace(spec, force_control=False), steps=80)
    assert r.harvested_J[1] < 0.5 * stretch_control.harvested_J[1]  # instability binds at lambda_m here


def test_the_steady_state_is_the_fixed_point_of_the_cycle_map():
    membrane, spec = seed_in_time(n=3, frequency=np.array([0.02, 1.0, 20.0]))
    spec = spec.broadcast(3)
    b = rate.branches_of(membrane, 3)
    ramps = rate.cycle_ramps(spec, 3)
    steady = rate.periodic_steady_state(b, ramps, np.zeros((3, 3)))
    assert steady.method == "newton" and steady.iterations <= 8
    again, _ = rate.cycle_map(b, ramps, steady.e)
    assert np.max(np.abs(again - steady.e)) < 1e-9
    # relaxation times of 10^4 periods: plain repetition cannot get there; Newton does
    slow = Branches(G, TAU * 1e3)
    far = rate.periodic_steady_state(slow, ramps, np.zeros((3, 3)), guess=False)
    assert far.found.all() and np.max(np.abs(rate.cycle_map(slow, ramps, far.e)[0] - far.e)) < 1e-9
    rep = rate.periodic_steady_state(slow, ramps, np.zeros((3, 3)), newton_iterations=0, repetitions=5, guess=False)
    assert not rep.found.any() and np.all(rep.change > 1e-9)
    # cycles a relaxed film takes: more for slower branches
    k = rate.cycles_to_steady_state(np.zeros((3, 3)), steady)
    assert np.all(k > 0) and k[2] > k[0]


def test_bench_script_runs_small_and_agrees_with_solve_ivp(capsys):
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import bench_rate
    finally:
        sys.path.pop(0)
    assert bench_rate.main(["--designs", "2", "--loop", "1"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("bench_rate:"))
    figures = dict(kv.split("=") for kv in line.split()[1:])
    assert float(figures["max_rel_diff"]) < 1e-6 and float(figures["max_residual"]) < 1e-6


def test_time_integration_converges_and_agrees_with_solve_ivp():
    membrane, spec = seed_in_time(n=2, frequency=np.array([0.05, 6.0]))
    coarse = RateSeedCycle.run(membrane, spec)
    fine = RateSeedCycle.run(membrane, spec, steps=2 * rate.DEFAULT_STEPS)
    assert np.all(np.abs(fine.harvested_J / coarse.harvested_J - 1) < 1e-7)
    assert np.all(np.abs(fine.first_cycle.harvested_J / coarse.first_cycle.harvested_J - 1) < 1e-7)
    for i in (1,):  # 6 Hz: the edge turns corners (breakdown, then tension)
        ref = _reference_cycle(membrane.take(np.array([i])), spec.take(np.array([i])), coarse.start_log_xi[i])
        assert coarse.harvested_J[i] == pytest.approx(ref["harvested"], rel=1e-6)
        assert coarse.viscous_J[i] == pytest.approx(ref["viscous"], rel=1e-6)
        assert coarse.stretch["d_prime"][i] == pytest.approx(ref["d_prime"], rel=1e-7)
        assert ref["end_log_xi"] == pytest.approx(coarse.start_log_xi[i], abs=1e-8)  # it repeats


def _reference_cycle(membrane, spec, e0):
    """One cycle by scipy's solve_ivp, written apart from core.rate (scripts/bench_rate.py)."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        from bench_rate import solve_ivp_cycle
    finally:
        sys.path.pop(0)
    return solve_ivp_cycle(membrane, spec, e0, rtol=1e-9)  # well inside the 1e-6 the tests ask


# --- the command line, the API and the figures -------------------------------------------------------


def test_cycle_run_in_time_from_the_command_line(tmp_path):
    res = runner.invoke(app, ["cycle", "run", str(EXAMPLE), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout, parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))
    for key in ("frequency_Hz", "power_W", "efficiency", "cycles_to_steady_state", "first_cycle", "steady_state"):
        assert key in doc, key
    e = doc["energy_J"]
    assert e["dissipated_viscous"] > 0 and e["dissipated_leakage"] > 0
    assert doc["power_W"] == pytest.approx(e["harvested"] * doc["frequency_Hz"], rel=1e-12)
    mech = e["stretch_work"] + e["relax_work_c_to_d"] + e["mechanical_work_d_to_a"]
    assert doc["efficiency"] == pytest.approx(e["harvested"] / mech, rel=1e-12)
    assert set(doc["first_cycle"]["energy_J"]) == set(e)
    assert abs(doc["balance_residual"]) < 1e-6 and doc["within_limits"]
    run = example_run()
    assert run.power_W == pytest.approx(doc["power_W"], rel=1e-12) and run.dissipated_J["viscous"] > 0
    assert run.first_cycle.harvested_J == pytest.approx(doc["first_cycle"]["energy_J"]["harvested"], rel=1e-12)
    first = run.first_cycle.to_dict()  # the first cycle's own document: its film's approach to the steady state
    assert first["energy_J"]["harvested"] == doc["first_cycle"]["energy_J"]["harvested"]
    assert first["cycles_to_steady_state"] == doc["cycles_to_steady_state"]
    assert first["steady_state"]["viscous_stretch_at_a"] == pytest.approx([2.5] * 3)  # relaxed at lambda_min


def test_figures_of_a_cycle_in_time_hold_the_loop_the_slow_cycle_and_the_time_series(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from degcli.present import figures

    result = example_run().result
    saved = figures.save_cycle_figures(result, "x", tmp_path)
    assert sorted(p.name for p in saved) == ["stress_stretch.png", "time_series.png", "voltage_charge.png"]
    ax = figures.stress_stretch(result)
    labels = [line.get_label() for line in ax.get_lines()]
    assert "cycle at 1 Hz" in labels and "infinitely slow (elastic)" in labels
    loop = ax.get_lines()[0]
    assert np.ptp(loop.get_xdata()) > 1.0
    axes = figures.time_series(result)
    assert [a.get_ylabel() for a in axes] == ["stretch $\\lambda$ [-]", "stress $s$ [kPa]", "voltage $\\phi$ [kV]",
                                              "charge $Q$ [uC]"]
    t = axes[0].get_lines()[0].get_xdata()
    assert t[0] == 0 and t[-1] == pytest.approx(1.0) and np.all(np.diff(t) >= 0)
    q = axes[3].get_lines()[0].get_ydata()
    assert q[0] == 0 and q.max() == pytest.approx(result.charge_C("c")[0] * 1e6) and q[-1] == 0


def test_a_frequency_sweep_marks_the_best_power(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    args = ["sweep", "cycle.frequency", "--from", "0.01 Hz", "--to", "10 Hz", "--log", "--steps", "5", "-c", str(EXAMPLE)]
    res = runner.invoke(app, args + ["--out", str(tmp_path), "--json"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "sweep_cycle-timing-frequency.png").exists()
    doc = json.loads(res.stdout)
    table = {k: np.array([p[k] for p in doc["points"]]) for k in doc["points"][0]}
    f = table["cycle.timing.frequency"]
    assert f == pytest.approx(np.geomspace(0.01, 10, 5))
    assert table["power_W"] == pytest.approx(table["energy_J.harvested"] * f, rel=1e-12)
    ok = table["within_limits"].astype(bool)
    assert doc["best_power"]["power_W"] == pytest.approx(np.max(table["power_W"][ok]), rel=1e-12)
    from degcli.present.sweep_figures import sweep_rate_1d
    from degcli.sweeps import make_axis

    fig = sweep_rate_1d(make_axis(deg.load(EXAMPLE), "frequency", "0.01 Hz", "10 Hz", 5, True), table)
    labels = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("best power:") for t in labels)
    assert [ax.get_ylabel() for ax in fig.axes] == ["harvested per cycle [mJ]", "average power [mW]", "efficiency [-]"]
    line = fig.axes[1].get_lines()[0]
    assert line.get_ydata() == pytest.approx(table["power_W"] * 1e3)
    # (the best power of a streamed sweep, kept by the chunks' reduction: the next test)


def test_the_best_power_is_reduced_across_chunks_like_the_best_harvest():
    from degcli.sweeps import SweepSummary, best_index, summarise_chunk

    rng = np.random.default_rng(5)
    n = 23
    cols = {"x": np.arange(n, dtype=float), "energy_J.harvested": rng.random(n), "power_W": rng.random(n),
            "within_limits": rng.random(n) < 0.6}
    cols["power_W"][3] = np.nan
    cols["within_limits"][8:12] = False  # a chunk with no design within limits
    summary = SweepSummary(n, kept={})
    for start in range(0, n, 4):
        part = {k: v[start:start + 4] for k, v in cols.items()}
        summary.add(summarise_chunk(part, start, np.array([], int)))
    assert summary.best == best_index(cols) and summary.best_power == best_index(cols, "power_W")
    assert summary.best_power_row["x"] == summary.best_power and summary.best_power != summary.best

def test_viscoelastic_parameters_sweep_like_any_other():
    design = deg.load(EXAMPLE)
    grid = deg.sweep(design, [("material.viscoelastic.shear_moduli.0", "0 kPa", "40 kPa", 2),
                              ("relaxation_times", "0.1 s", "10 s", 2), ("sigma_0", "0 S/m", "1e-12 S/m", 2)])
    v = grid["energy_J.dissipated_viscous"].reshape(2, 2, 2)
    leak = grid["energy_J.dissipated_leakage"].reshape(2, 2, 2)
    assert np.all(v[1] > v[0])
    assert np.all(v[1, 1] != v[1, 0]) and np.all(v[0, 1] == v[0, 0])  # a branch with no spring: its tau is moot
    assert np.all(leak[..., 0] == 0) and np.all(leak[..., 1] > 0)


def test_a_sweep_in_time_on_processes_is_the_sweep_on_one_thread_and_stops_cleanly(tmp_path):
    """Cycles in time hold the GIL in their time steps, so a sweep of them runs its chunks on processes:
    interrupted after its first chunk, the chunks running finish their part, and the resumed file holds the
    numbers of the sweep on one thread, bit for bit."""
    pytest.importorskip("pyarrow")
    from degcli.sinks import FileSink, read_sweep, sweep_metadata
    from degcli.sweeps import MemorySink, make_axis, stream_sweep

    design = Design.load(EXAMPLE)
    axes = [make_axis(design, "phi_in", "0.5 kV", "4 kV", steps=4)]
    here = MemorySink()
    stream_sweep(design, axes, [here], chunk=2, workers=1)
    one_thread = here.columns()

    out = tmp_path / "t.parquet"

    def stop(done):
        if done >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        with FileSink(out, sweep_metadata(design, axes), parts=True) as sink:
            stream_sweep(design, axes, [sink], chunk=2, workers=2, progress=stop)
    with FileSink(out, sweep_metadata(design, axes), parts=True, resume=True) as sink:
        stream_sweep(design, axes, [sink], chunk=2, workers=2)
    table, _ = read_sweep(out)
    assert table.num_rows == 4 and set(one_thread) <= set(table.column_names)
    for k, v in one_thread.items():
        got = table[k].to_numpy(zero_copy_only=False)
        assert np.array_equal(got, v, equal_nan=v.dtype.kind == "f"), k


def test_limits_in_time_say_when_the_film_goes_slack_uncharged(tmp_path):
    cfg = tmp_path / "slack.toml"
    cfg.write_text(EXAMPLE.read_text().replace("lambda_min = 2.5", "lambda_min = 1.0"))
    res = runner.invoke(app, ["limits", str(cfg)])
    assert res.exit_code == 3, res.output
    text = " ".join(res.stdout.split())
    assert "goes slack with no charge on it" in text and "violates tension at a" in text
    ok = runner.invoke(app, ["limits", str(EXAMPLE)])
    assert ok.exit_code == 0 and "goes slack" not in ok.stdout


@pytest.mark.parametrize("edit, message", [
    (None, "cycle.timing: missing; [material.viscoelastic] needs the cycle's timing"),
    (('frequency = "1 Hz"', 'frequency = "-1 Hz"'), "cycle.timing.frequency: must be positive"),
    (('frequency = "1 Hz"', 'frequency = "0 Hz"'), "cycle.timing.frequency: must be positive"),
    (('frequency = "1 Hz"', 'frequency = "1 Hz"\nperiod = "1 s"'), "give exactly one of frequency or period"),
    (('frequency = "1 Hz"', 'frequency = "1 kV"'), "cycle.timing.frequency: '1 kV' is not a frequency"),
    (('frequency = "1 Hz"', 'frequency = "nan Hz"'), "cycle.timing.frequency"),
    (("stretch_fraction = 0.5", "stretch_fraction = 1.5"), "cycle.timing.stretch_fraction"),
    (('profile = "linear"', 'profile = "sine"'), "cycle.timing.profile: 'sine' is not one of"),
])
def test_bad_timing_is_one_line(tmp_path, edit, message):
    cfg = tmp_path / "bad.toml"
    text = EXAMPLE.read_text()
    cfg.write_text(text.split("\n[cycle.timing]")[0] if edit is None else text.replace(*edit))
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert res.exit_code == 1, res.output
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr


@pytest.mark.parametrize("block, message", [
    ('[material.viscoelastic]\nshear_moduli = ["-1 kPa"]\nrelaxation_times = ["1 s"]',
     "material.viscoelastic.shear_moduli.0: must not be negative"),
    ('[material.viscoelastic]\nshear_moduli = ["1 kPa"]\nrelaxation_times = ["0 s"]',
     "material.viscoelastic.relaxation_times.0: must be positive"),
    ('[material.viscoelastic]\nshear_moduli = ["1 kPa", "2 kPa"]\nrelaxation_times = ["1 s"]',
     "material.viscoelastic.relaxation_times: 1 given for 2 shear_moduli"),
    ('[material.viscoelastic]\nshear_moduli = ["1 kPa"]\nrelaxation_time = ["1 s"]',
     "material.viscoelastic.relaxation_time: unknown key (did you mean relaxation_times?)"),
    ('[material.viscoelastic]\nshear_moduli = ["1 kPa"]\nrelaxation_times = ["inf s"]',
     "material.viscoelastic.relaxation_times.0"),
    ('[material.leakage]\nsigma_0 = "-1e-14 S/m"\nfield_scale = "40 MV/m"', "material.leakage.sigma_0: must not be negative"),
    ('[material.leakage]\nsigma_0 = "1e-14 S/m"\nfield_scale = "40 kPa"', "material.leakage.field_scale: '40 kPa' is not an electric field"),
])
def test_bad_dissipation_blocks_are_one_line(tmp_path, block, message):
    text = (ROOT / "configs" / "vhb4910.toml").read_text()
    text = text.replace("[material.breakdown]", block + "\n\n[material.breakdown]")
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text + '\n[cycle.timing]\nfrequency = "1 Hz"\n')
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert res.exit_code == 1, res.output
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr


# --- deg fit viscoelastic ------------------------------------------------------------------------

VISCO_DATA = ROOT / "configs" / "data" / "synthetic_vhb4910_viscoelastic.csv"


def test_fit_viscoelastic_recovers_the_branches_of_the_synthetic_test(tmp_path):
    """The shipped data: the preset's branches beside the seed's Ogden spring, 0.3 kPa noise."""
    cfg = tmp_path / "design.toml"
    seed = (ROOT / "configs" / "vhb4910.toml").read_text()
    cfg.write_text(seed + '\n[cycle.timing]\nfrequency = "1 Hz"\n')
    res = runner.invoke(app, ["fit", "viscoelastic", str(VISCO_DATA), "--json", "--write", str(cfg)])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    G, tau = np.array(doc["shear_moduli_Pa"]), np.array(doc["relaxation_times_s"])
    sG, stau = np.array(doc["stderr"]["shear_moduli_Pa"]), np.array(doc["stderr"]["relaxation_times_s"])
    truth_G, truth_tau = np.array([26.06e3, 26.53e3, 10.83e3]), np.array([0.6074, 6.56, 61.25])
    assert np.all(np.abs(G - truth_G) < 3 * sG) and np.all(np.abs(tau - truth_tau) < 3 * stau)
    assert np.all(np.abs(G / truth_G - 1) < 0.05) and np.all(np.abs(tau / truth_tau - 1) < 0.08)
    assert doc["rmse_Pa"] == pytest.approx(300.0, rel=0.1)  # the noise it was made with
    # written into the config, which then runs in time once it has a timing
    written = Design.load(cfg).config.material.viscoelastic
    assert written.shear_moduli == pytest.approx(G, rel=1e-9)
    assert written.source.startswith("fitted by deg fit viscoelastic to synthetic_vhb4910_viscoelastic.csv")


def test_fit_viscoelastic_without_noise_is_exact(tmp_path):
    from degcli.fit.viscoelastic import branch_responses, fit_branches

    t = np.arange(0.0, 120.0 + 1e-9, 0.5)
    lam = np.interp(t, [0, 30, 70, 100, 120], [1, 2.5, 2.5, 1, 1])
    eq = Hyperelastic("ogden", {"mu": np.array([29.54e3]), "alpha": np.array([1.615])})
    stress = np.ravel(eq.stress(lam, "planar")) + branch_responses(t, lam, [4.0, 40.0], "planar") @ [20e3, 8e3]
    fit = fit_branches(t, lam, stress, eq, "planar", 2)
    assert fit.shear_moduli_Pa == pytest.approx([20e3, 8e3], rel=1e-6)
    assert fit.relaxation_times_s == pytest.approx([4.0, 40.0], rel=1e-6)
    # --write into a config that cannot take branches (no timing): refused, the file as it was
    data, cfg = tmp_path / "planar.csv", tmp_path / "design.toml"
    data.write_text("time_s,stretch,stress_Pa\n" + "\n".join(f"{a},{b},{c}" for a, b, c in zip(t, lam, stress)))
    seed = (ROOT / "configs" / "vhb4910.toml").read_text()
    cfg.write_text(seed)
    res = runner.invoke(app, ["fit", "viscoelastic", str(data), "--mode", "planar", "--branches", "2", "--write", str(cfg)])
    assert res.exit_code == 1 and "cycle.timing: missing" in res.stderr and cfg.read_text() == seed


@pytest.mark.parametrize("rows, args, message", [
    ("time_s,stretch,stress_kPa\n0,1,0\n1,1.1,1\n1,1.2,2\n3,1.3,3\n4,1.4,4\n5,1.5,5\n6,1.6,6\n7,1.7,7\n8,1.8,8\n",
     ["--branches", "1"], "time must increase from sample to sample"),
    ("time_s,stretch,stress_kPa\n0,1,0\n1,1.5,10\n2,2,20\n", ["--branches", "2"], "3 points cannot determine 2 branches"),
    ("time_s,stretch,stress_kPa\n0,1,0\n1,1.5,10\n2,2,20\n", ["--branches", "0"], "--branches: need 1 to 8"),
    ("time,stretch\n0,1\n1,2\n", [], "no column 'stress'"),
])
def test_fit_viscoelastic_bad_input(tmp_path, rows, args, message):
    p = tmp_path / "d.csv"
    p.write_text(rows)
    res = runner.invoke(app, ["fit", "viscoelastic", str(p), *args])
    assert res.exit_code == 1 and message in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.output


def test_fit_viscoelastic_refuses_data_that_cannot_determine_the_branches(tmp_path):
    """Elastic data (the equilibrium spring alone) and too many branches for what the data hold."""
    from degcli.fit.viscoelastic import branch_responses

    t = np.arange(0.0, 60.0 + 1e-9, 0.5)
    lam = np.interp(t, [0, 30, 60], [1, 2, 1])
    eq = Hyperelastic("ogden", {"mu": np.array([29.54e3]), "alpha": np.array([1.615])})
    elastic = np.ravel(eq.stress(lam, "uniaxial"))
    one_branch = elastic + branch_responses(t, lam, [5.0], "uniaxial") @ [15e3]
    for stress, args, message in ((elastic, ["--branches", "1"], "the data show no viscoelasticity"),
                                  (one_branch, ["--branches", "3"], "the data cannot determine 3 branches")):
        p = tmp_path / "d.csv"
        p.write_text("time_s,stretch,stress_Pa\n" + "\n".join(f"{a},{b},{c}" for a, b, c in zip(t, lam, stress)))
        res = runner.invoke(app, ["fit", "viscoelastic", str(p), *args])
        assert res.exit_code == 1 and message in res.stderr, res.output


# --- paths in time the other tests do not take --------------------------------------------------------


def test_a_film_with_leakage_and_no_branches():
    """Leakage alone: the cycle runs in time (no branches), its balance closes with the leak's dissipation,
    the leak only costs harvest, and a vanishing conductivity is the elastic cycle."""
    elastic = run_cycle(*Design.load().batch())
    membrane, spec = seed_in_time(n=3, branches=None, leakage=(np.array([0.0, 1e-13, 1e-11]), 40e6))
    r = run_cycle(membrane, spec)
    assert isinstance(r, InTime)
    assert np.all(np.abs(r.balance_residual) < 1e-6)
    assert r.leakage_J[0] == 0.0 and 0.0 < r.leakage_J[1] < r.leakage_J[2]
    assert r.harvested_J[0] == pytest.approx(float(elastic.harvested_J[0]), rel=1e-9)
    assert r.harvested_J[2] < r.harvested_J[1] < r.harvested_J[0]
    assert np.all(r.viscous_J == 0.0)


def test_a_batch_in_time_larger_than_its_blocks_equals_its_designs_one_by_one():
    """More designs than a block of the stepper holds (over 16): each design gets what it gets alone."""
    n = 19
    freq = np.geomspace(0.05, 5.0, n)
    membrane, spec = seed_in_time(n=n, frequency=freq)
    batch = run_cycle(membrane, spec)
    for i in (0, 7, 16, 18):
        m1, s1 = seed_in_time(n=1, frequency=np.array([freq[i]]))
        one = run_cycle(m1, s1)
        assert batch.harvested_J[i] == pytest.approx(float(one.harvested_J[0]), rel=1e-10), i
        assert batch.power_W[i] == pytest.approx(float(one.power_W[0]), rel=1e-10), i


def test_a_fit_with_no_start_that_converges_is_bad_data(monkeypatch):
    from degcli.fit import tensile
    from degcli.fit.data import DataError
    from scipy import optimize

    lam = np.linspace(1.1, 3.0, 12)

    def never(*args, **kw):
        raise ValueError("x0 is infeasible")

    monkeypatch.setattr(optimize, "least_squares", never)
    with pytest.raises(DataError, match="no start of the neo_hookean fit converged"):
        tensile.fit_tensile(lam, 2e4 * (lam - lam**-2), "neo_hookean")


def test_relaxation_times_outside_the_test_are_warned_about():
    """A branch whose relaxation time the test cannot see (far shorter than its sampling, or longer than the
    test) is named in a warning, not reported as measured."""
    from degcli.fit.viscoelastic import _time_warnings

    t = np.linspace(0.0, 10.0, 101)  # 0.1 s sampling, 10 s long
    w = _time_warnings(t, np.array([0.001, 1.0, 1000.0]))
    assert any("branch 0" in x and "shorter than the sampling" in x for x in w)
    assert any("branch 2" in x and "longer than the test" in x for x in w)
    assert not any("branch 1" in x for x in w)


# --- paths the cycles above do not take ---------------------------------------------------------------


def test_repetition_after_newton_reaches_newtons_fixed_point():
    """Fast branches (relaxed within a few cycles): one Newton iteration, then repetition of the cycle
    settles every design, at the fixed point that Newton alone finds."""
    membrane, spec = seed_in_time(n=2, frequency=np.array([0.02, 0.05]))
    spec = spec.broadcast(2)
    fast = Branches(G, TAU * 1e-2)
    ramps = rate.cycle_ramps(spec, 2)
    newton = rate.periodic_steady_state(fast, ramps, np.zeros((2, 3)))
    assert newton.found.all()
    mixed = rate.periodic_steady_state(fast, ramps, np.zeros((2, 3)), newton_iterations=1, repetitions=400,
                                       guess=False)
    assert mixed.method == "newton, then repetition" and mixed.found.all()
    assert mixed.iterations > 1
    assert np.max(np.abs(mixed.e - newton.e)) < 1e-8
    again, _ = rate.cycle_map(fast, ramps, mixed.e)
    assert np.max(np.abs(again - mixed.e)) < 1e-9


def test_a_step_with_more_corners_than_pieces_takes_the_rest_in_one(monkeypatch):
    """At 6 Hz the edge turns corners (breakdown, then tension). Split into no pieces at all, every step
    that holds a corner is taken whole after its first attempt: the cycle still closes its balance, and
    it lands within the step's error of the cycle split at its corners."""
    membrane, spec = seed_in_time(n=1, frequency=6.0)
    exact = RateSeedCycle.run(membrane, spec)
    calls = {"n": 0}
    original = rate._Edge.corner_steps  # (either engine's way: the ramp's series or the steps')

    def no_pieces(self, J, t, e, dt, cap_sq, mode0, mode1, corners=3):
        calls["n"] += 1
        return original(self, J, t, e, dt, cap_sq, mode0, mode1, corners=0)

    monkeypatch.setattr(rate._Edge, "corner_steps", no_pieces)
    lumped = RateSeedCycle.run(membrane, spec)
    assert calls["n"] > 0
    assert np.all(np.abs(lumped.balance_residual) < 1e-6)
    assert lumped.harvested_J[0] == pytest.approx(exact.harvested_J[0], rel=1e-4)

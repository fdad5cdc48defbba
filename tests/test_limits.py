"""deg limits: pull-in, EMI, the operating window, violations and exit status."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from degcli.cli.main import app
from degcli.design import Design
from degcli.core import limits, margins
from degcli.core.verdict import verdict
from degcli.present.report import violation_text
from degcli.core.cycles import CycleSpec, run_seed_cycle

from conftest import make_membrane, write_seed_config

runner = CliRunner()


def test_neo_hookean_pull_in_is_zhao_and_suo():
    mu, eps, L3 = 1e5, 4e-11, 1e-3
    m = make_membrane("neo_hookean", {"mu": mu}, eps=eps, L=(0.04, 0.04, L3))
    p = margins.pull_in(m)
    assert p.stretch == pytest.approx(2 ** (1 / 3), rel=1e-10)
    assert p.voltage_V / L3 * np.sqrt(eps / mu) == pytest.approx(0.6874, abs=5e-5)
    assert np.isnan(p.snap_stretch)  # neo-Hookean never stiffens back


@settings(max_examples=40, deadline=None)
@given(model=st.sampled_from(["ogden", "neo_hookean", "gent"]), mu=st.floats(1e3, 1e6),
       alpha=st.floats(0.5, 3.0), Jlim=st.floats(20.0, 200.0))
def test_emi_criterion_is_the_voltage_peak_on_the_tension_curve(model, mu, alpha, Jlim):
    params = {"ogden": {"mu": [mu], "alpha": [alpha]}, "neo_hookean": {"mu": mu},
              "gent": {"mu": mu, "Jlim": Jlim}}[model]
    m = make_membrane(model, params)
    p = margins.pull_in(m)
    if np.isnan(p.stretch):  # e.g. Ogden with alpha >= 3 stiffens too fast to pull in
        return
    lam = p.stretch
    # EMI boundary and tension boundary meet at the peak ...
    assert limits.emi_boundary_sq(m, lam)[0] == pytest.approx(limits.tension_boundary_sq(m, lam)[0], rel=1e-8)
    # ... which is a local maximum of the free membrane's voltage
    h = 1e-4 * lam
    v = margins.free_membrane_voltage(m, np.array([lam - h, lam, lam + h]))
    assert v[1] >= v[0] and v[1] >= v[2]
    assert margins.free_membrane_voltage(m, lam)[0] == pytest.approx(p.voltage_V, rel=1e-12)


def test_gent_snaps_through_after_pull_in():
    m = make_membrane("gent", {"mu": 1e5, "Jlim": 50.0})
    p = margins.pull_in(m)
    assert p.snap_stretch > p.stretch and p.snap_voltage_V < p.voltage_V
    v = margins.free_membrane_voltage(m, np.linspace(p.stretch, p.snap_stretch, 50))
    assert np.all(v >= p.snap_voltage_V * (1 - 1e-12)) and np.all(v <= p.voltage_V * (1 + 1e-12))


@pytest.mark.parametrize("safety", [1.0, 2.0])
def test_window_edge_is_where_c_reaches_the_binding_limit(safety):
    m = make_membrane()
    r = run_seed_cycle(m, CycleSpec(lambda_m=4.0, phi_in_V=1000.0, breakdown_safety=safety))
    w = margins.operating_window(r)
    assert w.binding == ("tension" if safety == 1.0 else "breakdown")
    edge = run_seed_cycle(m, CycleSpec(lambda_m=4.0, phi_in_V=w.phi_in_max_V, breakdown_safety=safety))
    lam, D = edge.stretch["c"], edge.displacement["c"]
    if w.binding == "tension":
        assert abs(edge.nominal_stress_Pa("c")[0]) < 1e-9 * m.material.stress(4.0)[0]
    else:
        assert m.true_field(lam, D)[0] == pytest.approx(m.breakdown.field(4.0)[0] / safety, rel=1e-12)
    assert not edge.started_outside[0]  # on the edge is within
    assert verdict(edge).violations() == []
    assert w.charge_max_C == pytest.approx(edge.charge_C("c")[0], rel=1e-12)
    # a little more and c is beyond it
    over = run_seed_cycle(m, CycleSpec(lambda_m=4.0, phi_in_V=1.001 * w.phi_in_max_V, breakdown_safety=safety))
    assert over.started_outside[0]
    assert violation_text(verdict(over).violations()[0]).startswith(f"{w.binding} along b->c")


def test_seed_section_3_1():
    r = run_seed_cycle(*Design.load().batch())
    w = margins.operating_window(r)
    assert r.charge_C("c")[0] == pytest.approx(19.79e-6, rel=1e-3)
    assert w.binding == "tension"
    assert w.charge_max_C > 4 * r.charge_C("c")[0]
    assert verdict(r).violations() == []
    res = runner.invoke(app, ["limits"])
    assert res.exit_code == 0
    out = " ".join(res.stdout.split())
    assert "loads Q_m = 19.79 uC" in out and "93.63 uC (4.731 kV) before tension" in out
    assert "within all limits" in out


@pytest.mark.parametrize("name, edits, limit", [
    ("breakdown", [("breakdown_safety = 1.0", "breakdown_safety = 2.0"), ('phi_in = "1 kV"', 'phi_in = "3 kV"')],
     "breakdown along b->c"),
    ("tension", [('phi_in = "1 kV"', 'phi_in = "5 kV"')], "tension along b->c"),
    ("slack", [('min_stress = "0 Pa"', 'min_stress = "5 kPa"')], "tension at a"),
    ("instability", [('min_stress = "0 Pa"', 'min_stress = "0 Pa"\nmechanical_control = "force"')],
     "instability along c->d'"),
    ("rupture", [("# rupture_stretch = 6.0", "rupture_stretch = 3.5")], "rupture along a->b"),
])
def test_each_limit_violated_in_turn(tmp_path, name, edits, limit):
    p = write_seed_config(tmp_path, name, edits)
    res = runner.invoke(app, ["limits", str(p), "--json"])
    assert res.exit_code == 3, res.output
    doc = json.loads(res.stdout)
    assert doc["within_limits"] is False
    assert doc["violations"][0].startswith(limit)
    res = runner.invoke(app, ["limits", str(p)])
    assert res.exit_code == 3 and "verdict: the cycle violates" in res.stdout


def test_instability_does_not_fail_under_stretch_control(tmp_path):
    doc = json.loads(runner.invoke(app, ["limits", "--json"]).stdout)
    assert doc["mechanical_control"] == "stretch"
    assert doc["legs"]["d_prime_a"]["worst"]["emi_ratio"] < 1  # reported ...
    assert doc["within_limits"] is True  # ... but not a failure


def test_json_keys_and_boundary_states_are_within():
    res = runner.invoke(app, ["limits", "--json"])
    doc = json.loads(res.stdout)
    assert set(doc["states"]) == {"a", "b", "c", "d_prime"}
    for row in doc["states"].values():
        assert {"breakdown_ratio", "tension_margin_Pa", "emi_ratio", "rupture_ratio", "in_fit_range",
                "binding"} <= set(row)
    assert set(doc["legs"]) == {"a_b", "b_c", "c_d_prime", "d_prime_a"}
    assert all({"worst", "at_stretch"} <= set(v) for v in doc["legs"].values())
    assert {"phi_in_max_V", "charge_max_C", "binding"} <= set(doc["window"])
    assert set(doc["pull_in"]) == {"stretch", "voltage_V", "snap_stretch", "snap_voltage_V", "dead_load_Pa",
                                   "dead_load_N_per_edge", "start_stretch"}
    # d' and the d'->a path lie on the tension boundary: rounding does not make them violations
    assert abs(doc["states"]["d_prime"]["tension_margin_Pa"]) < 1e-6
    assert doc["states"]["a"]["breakdown_ratio"] is None  # no charge: infinitely far


def test_region_figure_content(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from degcli.present.figures import region

    p = write_seed_config(tmp_path, "r", [("# rupture_stretch = 6.0", "rupture_stretch = 4.5"),
                               ('# phi_out = "5 kV"', 'phi_out = "8 kV"')])
    r = run_seed_cycle(*Design.load(p).batch())
    fig = region(r, title="t")
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    for want in ("allowable states", "breakdown, E = E_B", "loss of tension, s = 0 kPa",
                 "instability (EMI), voltage control", "rupture, stretch 4.5", "cycle", "output voltage, phi = phi_out"):
        assert want in labels
    ax1, ax2 = fig.axes[:2]
    emi = [line for line in ax1.get_lines() if line.get_label().startswith("instability")][0]
    assert emi.get_linestyle() == "--"
    res = runner.invoke(app, ["limits", str(p), "--plot", "--out", str(tmp_path)])
    assert (tmp_path / "limits_region.png").exists() and res.exit_code in (0, 3)


# --- pull-in under an equal-biaxial dead load (Zhao & Suo 2007) ----------------------------------

def test_zero_dead_load_is_the_free_membrane():
    m = make_membrane("neo_hookean", {"mu": 1e5}, eps=4e-11)
    assert margins.pull_in(m, dead_stress_Pa=0.0) == margins.pull_in(m)
    assert margins.pull_in(m).stretch == pytest.approx(2 ** (1 / 3), rel=1e-10)


@pytest.mark.parametrize("model, params, load_Pa", [
    ("gent", {"mu": 3e4, "Jlim": 30.0}, 12.5e3),
    ("gent", {"mu": 3e4, "Jlim": 60.0}, 5e3),
    ("neo_hookean", {"mu": 2e4}, 4e3),
    ("ogden", {"mu": [29.54e3], "alpha": [1.615]}, 8e3),
])
def test_folds_under_a_dead_load_match_a_dense_scan_of_equilibrium(model, params, load_Pa):
    m = make_membrane(model, params)
    p = margins.pull_in(m, dead_stress_Pa=load_Pa)
    # equilibrium s_mech(lam) - eps (phi / L3)^2 lam^3 = s_P on a dense grid of stretches, solved for phi
    top = float(np.ravel(m.material.max_stretch())[0])
    lam = np.linspace(1.0, min(20.0, 0.999 * top), 2_000_001)
    s = m.material.stress(lam[:, None])[:, 0]
    eps, L3 = float(m.permittivity_F_per_m[0]), float(m.L3_m[0])
    ok = s >= load_Pa
    assert lam[ok][0] == pytest.approx(p.start_stretch, abs=1e-5)
    phi = np.where(ok, L3 * np.sqrt(np.maximum(s - load_Pa, 0) / (eps * lam**3)), np.nan)
    interior = np.flatnonzero(ok[1:-1] & (phi[1:-1] >= phi[:-2]) & (phi[1:-1] > phi[2:])) + 1
    assert interior.size, "the scan finds a pull-in"
    k = interior[0]
    assert p.stretch == pytest.approx(lam[k], abs=1e-4)
    assert p.voltage_V == pytest.approx(phi[k], rel=1e-8)
    minima = np.flatnonzero(ok[1:-1] & (phi[1:-1] <= phi[:-2]) & (phi[1:-1] < phi[2:])) + 1
    minima = minima[minima > k]
    if model == "gent":
        assert minima.size, "a stiffening film has a lower fold"
        j = minima[0]
        assert p.snap_stretch == pytest.approx(lam[j], abs=1e-4)
        assert p.snap_voltage_V == pytest.approx(phi[j], rel=1e-8)
    else:
        assert not minima.size and np.isnan(p.snap_stretch)
    # a dead load lowers the pull-in voltage of the free membrane's curve and moves it to larger stretch
    free = margins.pull_in(m)
    assert p.start_stretch > 1.0 and p.stretch > free.stretch


def test_limits_cli_dead_load(tmp_path):
    res = runner.invoke(app, ["limits", "--dead-load", "0.5 N", "--json"])
    assert res.exit_code == 0, res.output
    p = json.loads(res.stdout)["pull_in"]
    assert p["dead_load_Pa"] == pytest.approx(0.5 / (0.04 * 1e-3))
    assert p["dead_load_N_per_edge"] == pytest.approx(0.5)
    same = json.loads(runner.invoke(app, ["limits", "--dead-load", "12.5 kPa", "--json"]).stdout)["pull_in"]
    assert same["stretch"] == pytest.approx(p["stretch"], rel=1e-12)
    res = runner.invoke(app, ["limits", "--dead-load", "0.5 N", "--plot", "--out", str(tmp_path)])
    assert (tmp_path / "pull_in.png").exists()
    assert "under a dead load of 0.5 N per edge" in res.stdout


@pytest.mark.parametrize("value", ["2 kV", "-1 N", "nan", "inf kPa", "abc", "2"])
def test_limits_cli_bad_dead_load(value):
    res = runner.invoke(app, ["limits", "--dead-load", value])
    assert res.exit_code == 1
    assert res.stderr.startswith("deg: error: --dead-load:") and res.stderr.count("\n") == 1


def test_pull_in_figure_content():
    import matplotlib

    matplotlib.use("Agg")
    from degcli.design import Design
    from degcli.core.cycles import run_cycle
    from degcli.core.analysis import analyse_limits
    from degcli.present.figures import pull_in_figure

    r = run_cycle(*Design.load().batch(), "seed")
    fig = pull_in_figure(analyse_limits(r, dead_stress_Pa=5e3))
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert labels[0] == "equilibrium, dead load 5 kPa" and labels[1].startswith("pull-in: stretch ")
    assert fig.axes[0].get_lines()[0].get_ydata()[0] == 0.0


def test_a_taken_cache_reads_each_entry_by_its_own_indices():
    """limits.cache_take: the derivatives' entry and the stresses' (its first two) share what is taken, and each
    reads its own arrays, negative indices from its own end, beyond it an IndexError."""
    from degcli.core.limits import cache_take

    dw = tuple(np.full((3, 5), 100.0 * k) + np.arange(5) for k in range(4))
    idx = np.array([4, 0, 2])
    t = cache_take({"w": dw[:2], "dw": dw}, idx)
    assert t["w"][-1][0].tolist() == [104.0, 100.0, 102.0]
    assert t["dw"][-1][0].tolist() == [304.0, 300.0, 302.0]
    assert t["w"][1] is t["dw"][1]  # (taken once)
    with pytest.raises(IndexError):
        t["w"][3]
    assert [a[0, 0] for a in t["dw"]] == [4.0, 104.0, 204.0, 304.0]
    assert len(t["w"]) == 2 and [a[0, 1] for a in t["w"][::-1]] == [100.0, 0.0]

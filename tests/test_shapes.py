"""The textbook cycle shapes and the envelope (Koh et al. 2011): closed forms, energy closure, the envelope
against brute-force quadrature of the allowable region, and the shapes through config, CLI and API."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from conftest import MODEL_PARAMS, make_membrane, write_seed_config
from degcli.cli.main import app
from degcli.core import limits
from degcli.core.cycles import SHAPES, CycleSpec, run_cycle
from degcli.core.envelope import EDGE_LIMITS, edge_curves_sq, envelope_energy_J
from degcli.core.margins import slacks
from degcli.core.verdict import verdict

runner = CliRunner()
TEXTBOOK = ("constant_charge", "constant_voltage", "constant_field", "envelope")

PARAMS = MODEL_PARAMS


def _spec(**kw):
    base = dict(lambda_m=4.0, phi_in_V=1000.0)
    base.update(kw)
    n = max(np.size(v) for v in base.values())
    return CycleSpec(**base).broadcast(n)


def _closed_form(shape, m, spec):
    f = lambda x: float(np.ravel(x)[0])  # noqa: E731
    eps, V0, A0, L3 = f(m.permittivity_F_per_m), f(m.volume_m3), f(m.area_m2), f(m.L3_m)
    l1, l2, phi = f(spec.lambda_min), f(spec.lambda_m), f(spec.phi_in_V)

    def C(lam):
        return eps * lam**4 * A0 / L3

    if shape == "constant_charge":
        Q = C(l2) * phi
        return Q**2 * (1 / C(l1) - 1 / C(l2)) / 2
    if shape == "constant_voltage":
        return phi**2 * (C(l2) - C(l1)) / 2
    if shape == "constant_field":
        E = phi * l2**2 / L3
        return 2 * eps * E**2 * V0 * np.log(l2 / l1)
    raise KeyError(shape)


# --- closed forms and closure ------------------------------------------------------------

@settings(max_examples=60, deadline=None)
@given(shape=st.sampled_from(["constant_charge", "constant_voltage", "constant_field"]),
       model=st.sampled_from(sorted(PARAMS)), lambda_m=st.floats(1.2, 5.0), lambda_min=st.floats(1.0, 1.15),
       phi_in=st.floats(10.0, 2e4))
def test_textbook_shapes_match_their_closed_forms_and_close(shape, model, lambda_m, lambda_min, phi_in):
    m = make_membrane(*PARAMS[model])
    spec = _spec(lambda_m=lambda_m, lambda_min=lambda_min, phi_in_V=phi_in)
    r = run_cycle(m, spec, shape)
    expected = _closed_form(shape, m, spec)
    assert r.harvested_J[0] == pytest.approx(expected, rel=1e-10)
    assert abs(r.balance_residual[0]) < 1e-9
    assert [s.key for s in r.states] == ["a", "b", "c", "d"]


def test_seed_envelope_is_the_papers_number():
    m = make_membrane()
    env = envelope_energy_J(m, _spec())
    assert env[0] == pytest.approx(0.46172, abs=5e-6)
    r = run_cycle(m, _spec(), "envelope")
    assert r.harvested_J[0] == pytest.approx(env[0], rel=1e-12)
    assert r.fraction_of_envelope[0] == pytest.approx(1.0, rel=1e-12)
    # tension binds at every stretch with s_min = 0: the envelope is the stretching work W_mech(4) - W_mech(1)
    w = m.material.strain_energy
    assert env[0] == pytest.approx(float(m.volume_m3[0] * (w(4.0) - w(1.0))[0]), rel=1e-12)
    seed = run_cycle(m, _spec(), "seed")
    assert seed.envelope_J[0] == env[0]
    assert seed.fraction_of_envelope[0] == pytest.approx(0.2195011 / 0.4617157, rel=1e-5)


def test_envelope_of_a_constant_breakdown_field_is_its_closed_form():
    # constant E_B binding everywhere (a tall tension curve): 2 eps E_B^2 ln(l2/l1) / S^2 per volume
    m = make_membrane("neo_hookean", {"mu": 1e6}, breakdown_MV=[30.0])
    spec = _spec(lambda_m=3.0, lambda_min=1.2, breakdown_safety=1.5)
    env = envelope_energy_J(m, spec)[0]
    eps, V0 = m.permittivity_F_per_m[0], m.volume_m3[0]
    assert env == pytest.approx(V0 * 2 * eps * 30e6**2 * np.log(3.0 / 1.2) / 1.5**2, rel=1e-12)


# --- the envelope against brute force ----------------------------------------------------

def brute_force_envelope(m, spec, n_lam=8001, n_D=160):
    """V0 * integral 2 D_edge^2 / (eps lam^5) over a dense stretch grid, D_edge the first charge (from D = 0
    up, on a grid of n_D, then bisected) at which a state fails any counted limit or exceeds phi_out: from
    the limits' slacks, not from the edge curves."""
    l1 = float(spec.lambda_min[0])
    top = min(float(spec.lambda_m[0]), float(m.rupture_stretch[0]))
    lam = np.linspace(l1, top, n_lam)
    S = float(spec.breakdown_safety[0])
    s_min = float(spec.min_stress_Pa[0])
    force = bool(spec.force_control[0])
    phi_out = float(spec.phi_out_V[0])
    names = [limits.BREAKDOWN, limits.TENSION] + ([limits.INSTABILITY] if force else [])

    def ok(lam_, D_):
        sl = slacks(m, lam_, D_, S, s_min, names)
        good = np.ones(np.broadcast_shapes(np.shape(lam_), np.shape(D_)), bool)
        for name in names:
            good &= sl[name] >= 0.0
        if np.isfinite(phi_out):
            good &= m.voltage(lam_, D_) <= phi_out
        return good

    D_max = 1.05 * float(np.max(m.permittivity_F_per_m[0] * lam**2 * m.breakdown.field(lam[:, None])[:, 0]))
    D = np.linspace(0.0, D_max, n_D)[:, None]
    good = ok(lam[None, :], D)
    first_bad = np.argmax(~good, axis=0)
    edge = np.zeros(n_lam)
    live = good[0]  # columns where the uncharged film is allowed
    lo = np.where(live, D[np.maximum(first_bad - 1, 0), 0], 0.0)
    hi = np.where(live, D[first_bad, 0], 0.0)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        g = ok(lam, mid)
        lo, hi = np.where(g, mid, lo), np.where(g, hi, mid)
    edge = np.where(live, lo, 0.0)
    eps, V0 = float(m.permittivity_F_per_m[0]), float(m.volume_m3[0])
    return V0 * np.trapezoid(2.0 * edge**2 / (eps * lam**5), lam)


@pytest.mark.parametrize("model", sorted(PARAMS))
@pytest.mark.parametrize("case", ["three_limits", "force_control"])
def test_envelope_matches_brute_force_quadrature_of_the_region(model, case):
    m = make_membrane(*PARAMS[model])
    if case == "three_limits":
        spec = _spec(lambda_m=5.0, phi_out_V=12000.0, breakdown_safety=1.2, min_stress_Pa=500.0)
        expected_bind = {limits.TENSION, limits.BREAKDOWN, limits.OUTPUT_VOLTAGE}
    else:
        spec = _spec(lambda_m=5.0, phi_out_V=20000.0, breakdown_safety=1.5, min_stress_Pa=500.0,
                     force_control=True)
        expected_bind = {limits.TENSION, limits.BREAKDOWN} | ({limits.INSTABILITY} if model != "mooney_rivlin"
                                                               else set())
    lam = np.linspace(1.0, 5.0, 2001)[:, None]
    raw = edge_curves_sq(m, spec, lam)[:, :, 0]
    modes = np.where(raw.min(axis=0) > 0.0, np.argmin(raw, axis=0), -1)  # -1: no charge allowed
    binding = {EDGE_LIMITS[k] for k in set(modes.tolist()) if k >= 0}
    assert expected_bind <= binding
    env = envelope_energy_J(m, spec)[0]
    assert env == pytest.approx(brute_force_envelope(m, spec), rel=1e-6)
    r = run_cycle(m, spec, "envelope")
    assert abs(r.balance_residual[0]) < 1e-9
    assert r.harvested_J[0] == pytest.approx(env, rel=1e-10)
    assert verdict(r).within_limits[0] or min_stress_slack_at_a(m, spec)


def min_stress_slack_at_a(m, spec):
    """With s_min > 0 the uncharged film at lambda_min = 1 is slack: every cycle through a violates tension."""
    return float(m.material.stress(spec.lambda_min)[0]) < float(spec.min_stress_Pa[0])


def test_envelope_stops_at_the_rupture_stretch():
    m = make_membrane(rupture=3.0)
    full = envelope_energy_J(make_membrane(), _spec(lambda_m=3.0))[0]
    assert envelope_energy_J(m, _spec(lambda_m=4.0))[0] == pytest.approx(full, rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(model=st.sampled_from(sorted(PARAMS)), lambda_m=st.floats(1.3, 5.0), safety=st.floats(1.0, 3.0),
       phi_out=st.one_of(st.none(), st.floats(2e3, 3e4)), min_stress=st.floats(0.0, 3e3), force=st.booleans())
def test_every_shape_is_at_most_the_envelope_when_within_limits(model, lambda_m, safety, phi_out, min_stress, force):
    m = make_membrane(*PARAMS[model])
    spec = _spec(lambda_m=lambda_m, lambda_min=1.05, phi_in_V=300.0, breakdown_safety=safety,
                 phi_out_V=np.nan if phi_out is None else phi_out, min_stress_Pa=min_stress, force_control=force)
    env = envelope_energy_J(m, spec)[0]
    for shape in SHAPES:
        if shape == "seed" and phi_out is not None and phi_out <= 300.0:
            continue
        r = run_cycle(m, spec, shape)
        assert abs(r.balance_residual[0]) < 1e-9
        if verdict(r).within_limits[0]:
            assert r.harvested_J[0] <= env * (1 + 1e-9) + 1e-15


def test_a_batch_gives_each_design_its_own_envelope():
    lam_m = np.linspace(1.5, 5.0, 7)
    m = make_membrane(n=7)
    spec = _spec(lambda_m=lam_m, phi_out_V=np.where(np.arange(7) % 2, 12000.0, np.nan), breakdown_safety=1.2)
    batch = envelope_energy_J(m, spec)
    one = [envelope_energy_J(make_membrane(), spec.take(np.array([k])))[0] for k in range(7)]
    np.testing.assert_allclose(batch, one, rtol=1e-14)


# --- violations ---------------------------------------------------------------------------

def test_a_prescribed_shape_that_crosses_a_limit_is_reported_with_where_and_by_how_much():
    m = make_membrane()
    r = run_cycle(m, _spec(lambda_min=1.2), "constant_charge")  # open circuit: slack well before lambda_1
    v = {x.limit: x for x in verdict(r).violations(0)}
    assert set(v) == {"tension", "breakdown"}
    for x in v.values():
        assert x.kind == "leg" and x.where == "c->d"
        assert 2.0 < x.stretch < 2.5 and x.slack < -0.5
    assert v["tension"].stretch == pytest.approx(2.306, abs=0.04)  # where the seed's d' loses tension


# --- config, CLI, API -------------------------------------------------------------------------

def _shape_config(tmp_path, shape, extra=()):
    return write_seed_config(tmp_path, shape, [("lambda_m = ", f'shape = "{shape}"\nlambda_m = '), *extra])


@pytest.mark.parametrize("shape", TEXTBOOK)
def test_cycle_run_json_of_every_shape(tmp_path, shape):
    cfg = _shape_config(tmp_path, shape)
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout, parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))
    for key in ("shape", "states", "legs", "energy_J", "envelope_J", "fraction_of_envelope", "balance_residual",
                "violations", "within_limits"):
        assert key in doc
    assert doc["shape"] == shape
    assert list(doc["states"]) == ["a", "b", "c", "d"]
    assert [(leg["name"], leg["start"], leg["end"]) for leg in doc["legs"]] == [
        ("a->b", "a", "b"), ("b->c", "b", "c"), ("c->d", "c", "d"), ("d->a", "d", "a")]
    assert abs(doc["balance_residual"]) < 1e-9
    assert doc["envelope_J"] == pytest.approx(0.4617157, rel=1e-6)
    if doc["within_limits"]:
        assert doc["fraction_of_envelope"] == pytest.approx(doc["energy_J"]["harvested"] / doc["envelope_J"])
    else:  # a cycle that leaves its limits is no fraction of the most an allowed cycle converts
        assert doc["fraction_of_envelope"] is None and doc["violations"][0] in doc["fraction_of_envelope_reason"]
    if shape == "envelope":
        assert any("phi_in" in w and "not used" in w for w in doc["warnings"])


def test_seed_document_keeps_its_keys_and_gains_the_envelope():
    res = runner.invoke(app, ["cycle", "run", "--json", "--no-plot"])
    doc = json.loads(res.stdout)
    for key in ("d_prime_event", "infeasible", "harvest_to_stretch_work", "ideal_violations", "energy_J",
                "energy_density", "legs", "envelope_J", "fraction_of_envelope", "violations"):
        assert key in doc
    assert doc["energy_J"]["harvested"] == pytest.approx(0.2195011, rel=1e-6)
    assert doc["within_limits"] and doc["violations"] == []


def test_envelope_needs_no_phi_in_and_the_others_do(tmp_path):
    cfg = _shape_config(tmp_path, "envelope", [('phi_in = "1 kV"', "")])
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    assert not json.loads(res.stdout)["warnings"]
    cfg = _shape_config(tmp_path, "constant_voltage", [('phi_in = "1 kV"', "")])
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert res.exit_code == 1
    assert "cycle.phi_in: missing (the constant_voltage cycle is primed at phi_in)" in res.stderr


def test_limits_of_a_violating_shape_exit_3_with_the_violation(tmp_path):
    cfg = _shape_config(tmp_path, "constant_charge")
    res = runner.invoke(app, ["limits", str(cfg), "--json"])
    assert res.exit_code == 3
    doc = json.loads(res.stdout)
    assert doc["violations"][0].startswith("breakdown along c->d") or doc["violations"][0].startswith("tension")
    # more than the envelope, because it leaves the region: so it is reported as no fraction of it
    assert doc["fraction_of_envelope"] is None and "leaves its limits" in doc["fraction_of_envelope_reason"]


def test_sweep_of_lambda_m_on_the_envelope_is_koh_s_curve(tmp_path):
    cfg = _shape_config(tmp_path, "envelope", [('phi_in = "1 kV"', "")])
    res = runner.invoke(app, ["sweep", "lambda_m", "--from", "1.5", "--to", "4", "--steps", "6", "-c", str(cfg),
                              "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    h = [p["energy_J.harvested"] for p in doc["points"]]
    assert np.all(np.diff(h) > 0) and h[-1] == pytest.approx(0.4617157, rel=1e-6)
    assert all(p["within_limits"] for p in doc["points"])


def test_sweep_of_an_input_the_shape_does_not_use_is_refused(tmp_path):
    cfg = _shape_config(tmp_path, "envelope")
    res = runner.invoke(app, ["sweep", "phi_in", "-c", str(cfg), "--no-plot"])
    assert res.exit_code == 1
    assert "the envelope cycle does not use cycle.phi_in" in res.stderr


def test_api_runs_every_shape():
    import degcli as deg

    design = deg.load()
    for shape in SHAPES:
        run = deg.run_cycle(design.replace(shape=shape))
        assert run.result.shape == shape
        assert abs(run.balance_residual) < 1e-9
        assert run.to_dict()["shape"] == shape
    with pytest.raises(deg.ConfigError, match="cycle.shape: 'triangle' is not one of"):
        design.replace(shape="triangle")


# --- deg cycle compare ---------------------------------------------------------------------------

def test_compare_json_has_a_row_per_shape():
    res = runner.invoke(app, ["cycle", "compare", "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    rows = {r["shape"]: r for r in doc["rows"]}
    assert list(rows) == list(SHAPES)
    assert rows["seed"]["harvested_J"] == pytest.approx(0.2195011, rel=1e-6) and rows["seed"]["within_limits"]
    assert rows["envelope"]["fraction_of_envelope"] == pytest.approx(1.0, rel=1e-12)
    assert rows["constant_charge"]["first_violation"] in ("breakdown", "tension")
    assert doc["envelope_J"] == pytest.approx(0.4617157, rel=1e-6)
    for r in rows.values():
        assert r["J_per_m3"] == pytest.approx(r["harvested_J"] / 1.6e-6)


def test_compare_of_chosen_shapes_and_bad_shapes(tmp_path):
    res = runner.invoke(app, ["cycle", "compare", "--shapes", "seed,envelope", "--json", "--no-plot"])
    assert [r["shape"] for r in json.loads(res.stdout)["rows"]] == ["seed", "envelope"]
    res = runner.invoke(app, ["cycle", "compare", "--shapes", "seed,triangle", "--no-plot", "--out", str(tmp_path)])
    assert res.exit_code == 1
    assert res.stderr.strip() == ("deg: error: --shapes: 'triangle' is not a cycle shape (shapes: "
                                  + ", ".join(SHAPES) + ")")
    assert not list(tmp_path.iterdir())
    res = runner.invoke(app, ["cycle", "compare", "--shapes", " , ", "--no-plot"])
    assert res.exit_code == 1 and "--shapes: no shape given" in res.stderr
    cfg = _shape_config(tmp_path, "envelope", [('phi_in = "1 kV"', "")])
    res = runner.invoke(app, ["cycle", "compare", str(cfg), "--shapes", "envelope,constant_charge", "--no-plot"])
    assert res.exit_code == 1
    assert "--shapes: constant_charge: cycle.phi_in: missing" in res.stderr


def test_compare_figures_draw_every_shape_over_the_region(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import degcli as deg
    from degcli.present import figures

    cmp = deg.compare(deg.load())
    results = {k: r.result for k, r in cmp.runs.items()}
    for plane in ("stress", "voltage"):
        ax = figures.compare(results, plane)
        labels = [line.get_label() for line in ax.get_lines()]
        for shape in SHAPES:
            assert any(lab.startswith(f"{shape}: ") for lab in labels), (shape, labels)
        assert any(lab.startswith("breakdown") for lab in labels)
        assert any(c.get_label().startswith("allowable states") for c in ax.collections + ax.patches)
    res = runner.invoke(app, ["cycle", "compare", "--out", str(tmp_path)])
    assert res.exit_code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["compare_stress_stretch.png", "compare_voltage_charge.png"]


@pytest.mark.parametrize("model, kw", [
    # three pieces (breakdown, output voltage, tension) within one interval of the coarse scan
    ("ogden", dict(lambda_m=5.0, breakdown_safety=2.0, phi_out_V=12148.35)),
    ("neo_hookean", dict(lambda_m=5.02332, lambda_min=1.07860, breakdown_safety=1.83434, phi_out_V=11884.65,
                         min_stress_Pa=2464.03)),
    ("gent", dict(lambda_m=5.0, breakdown_safety=1.5, phi_out_V=20000.0, min_stress_Pa=500.0, force_control=True)),
])
def test_envelope_pieces_narrower_than_the_scan(model, kw):
    m = make_membrane(*PARAMS[model])
    spec = _spec(**kw)
    assert envelope_energy_J(m, spec)[0] == pytest.approx(brute_force_envelope(m, spec), rel=1e-6)


def test_compare_runs_by_default_the_shapes_the_config_can(tmp_path):
    cfg = _shape_config(tmp_path, "envelope", [('phi_in = "1 kV"', "")])
    res = runner.invoke(app, ["cycle", "compare", str(cfg), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [r["shape"] for r in doc["rows"]] == ["envelope"]
    assert set(doc["skipped"]) == set(SHAPES) - {"envelope"}


def test_phi_out_below_an_unused_phi_in_is_not_an_error(tmp_path):
    cfg = _shape_config(tmp_path, "envelope", [('# phi_out = "5 kV"', 'phi_out = "0.5 kV"')])
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output

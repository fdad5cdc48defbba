"""One verdict: `deg sweep`'s "within limits" and its best design agree with `deg limits`, design by design."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from degcli.cli.main import app
from degcli.core.batch import summarise_cycles
from degcli.core.cycles import run_seed_cycle
from degcli.core.verdict import verdict
from degcli.design import Design

from conftest import SEED_CONFIG, write_seed_config

runner = CliRunner()
SEED = Design.load()


def test_min_stress_and_force_control_fail_the_sweep_as_they_fail_limits(tmp_path):
    # the reproductions of the issue: deg limits exits 3, and the sweep used to call them within limits
    for name, edits in (("slack", [('min_stress = "0 Pa"', 'min_stress = "1 kPa"')]),
                        ("force", [('phi_in = "1 kV"', 'phi_in = "3 kV"'),
                                   ('min_stress = "0 Pa"', 'min_stress = "0 Pa"\nmechanical_control = "force"')])):
        cfg = write_seed_config(tmp_path, name, edits)
        assert runner.invoke(app, ["limits", str(cfg), "--json"]).exit_code == 3
        res = runner.invoke(app, ["sweep", "lambda_m", "--from", "4", "--to", "4.5", "--steps", "2", "-c", str(cfg),
                                  "--json", "--no-plot"])
        doc = json.loads(res.stdout)
        assert doc["points"][0]["within_limits"] is False and doc["best"] is None


@settings(max_examples=30, deadline=None)
@given(lam=st.floats(1.3, 5.0), phi=st.floats(100.0, 12000.0), min_stress=st.sampled_from([0.0, 500.0, 3000.0]),
       force=st.booleans(), safety=st.floats(1.0, 2.5), rupture=st.one_of(st.none(), st.floats(2.0, 6.0)))
def test_sweep_and_limits_agree_design_by_design(lam, phi, min_stress, force, safety, rupture):
    changes = {"lambda_m": lam, "phi_in": phi, "min_stress": min_stress, "breakdown_safety": safety}
    design = SEED.replace(**changes)
    if force:
        design = Design.from_dict({**design._data, "cycle": {**design._data["cycle"], "mechanical_control": "force"}})
    if rupture is not None:
        design = design.replace(rupture_stretch=rupture) if rupture > 1 else design
    from degcli.api import check_limits

    report = check_limits(design)
    membrane, spec = design.batch(3)  # a batch of three copies, several chunks
    batch = summarise_cycles(membrane, spec, design.shape, chunk=2)
    assert list(batch["within_limits"]) == [report.within_limits] * 3
    assert report.to_dict()["within_limits"] == report.within_limits


def test_the_verdict_of_a_batch_is_the_verdict_of_each_design():
    n = 40
    rng = np.random.default_rng(0)
    over = {"cycle.lambda_m": rng.uniform(1.3, 5.0, n), "cycle.phi_in": rng.uniform(100, 12000, n),
            "cycle.min_stress": rng.choice([0.0, 2000.0], n)}
    membrane, spec = SEED.batch(n, over)
    batch = verdict(run_seed_cycle(membrane, spec))
    assert batch.within_limits.any() and not batch.within_limits.all()
    for i in range(n):
        one = verdict(run_seed_cycle(*SEED.batch(1, {k: v[i:i + 1] for k, v in over.items()})))
        assert one.within_limits[0] == batch.within_limits[i]
        assert one.violations() == batch.violations(i)


@pytest.mark.parametrize("control", ["stretch", "force"])
@pytest.mark.parametrize("shape, lambda_min", [(s, 1.5) for s in ("seed", "envelope", "constant_voltage", "constant_charge",
                                                                   "constant_field")] + [("seed", 1.0)])
def test_a_uniaxial_verdict_reads_its_instability_exactly_where_it_counts(shape, lambda_min, control, monkeypatch):
    """Along a leg a free width's instability is estimated from its curve's table where it can neither be violated
    nor be the design's least (margins.slacks(least=...)): every check (violated, where, least slack) is the one
    of the exact ratio at every sample, under the verdict's tolerance and the optimiser's."""
    from degcli.core import margins
    from degcli.core import verdict as V
    from degcli.core.cycles import shape_class

    rng = np.random.default_rng(11)
    n = 600
    # (lambda_min 1: the seed's relaxation meets the tension and follows it down, its samples screened: Leg.screen)
    d = Design.load(SEED_CONFIG.parent / "uniaxial.toml").replace(mechanical_control=control, lambda_min=lambda_min)
    values = {"cycle.lambda_m": rng.uniform(1.3, 6.0, n), "cycle.phi_in": rng.uniform(100.0, 8000.0, n)}
    exact = margins.slacks

    def every_sample_exact(*a, **k):
        return exact(*a, **{**k, "least": None})

    def fresh():  # (a film remembers the widths its states were found at: each verdict on a run of its own)
        mem, spec = d.batch(n, values)
        return shape_class(mem, spec, shape).run(mem, spec)

    for tol in (1e-9, 1e-12):
        screened = verdict(fresh(), tolerance=tol)
        monkeypatch.setattr(V, "slacks", every_sample_exact)
        monkeypatch.setattr(V, "SCREEN_LEGS", False)  # (and every leg's samples exact: Leg.screen unused)
        reference = verdict(fresh(), tolerance=tol)
        monkeypatch.setattr(V, "slacks", exact)
        monkeypatch.setattr(V, "SCREEN_LEGS", True)
        assert np.array_equal(screened.within_limits, reference.within_limits)
        assert shape == "envelope" or control == "force" or 0 < reference.within_limits.sum() < n
        for a, b in zip(screened.checks, reference.checks, strict=True):
            assert (a.kind, a.where, a.limit) == (b.kind, b.where, b.limit)
            assert np.array_equal(a.bad, b.bad) and np.array_equal(a.stretch, b.stretch, equal_nan=True)
            assert np.array_equal(a.charge_C, b.charge_C, equal_nan=True)
            # (to rounding: a state's width may be found afresh or read from the widths the film remembers of the
            # roots found before it, and the screened verdict finds fewer)
            assert np.allclose(a.slack, b.slack, rtol=1e-12, atol=1e-14, equal_nan=True)


def test_a_free_curves_table_estimates_its_charge_within_its_bound():
    """The charge of a free width's instability curve from its table's cubic (no polish) is within the bound the
    table gives, against the polished roots, over the table's whole range."""
    from degcli.core import limits
    from degcli.core.kinematics import Uniaxial

    from conftest import MODEL_PARAMS, make_membrane

    estimated = 0
    for model in sorted(MODEL_PARAMS):
        name, params = MODEL_PARAMS[model]
        m = make_membrane(name, params) if name != "ogden" else make_membrane(params=params)
        from dataclasses import replace
        m = replace(m, loading=Uniaxial())
        lam = np.linspace(1.05, 5.0, 2001)[:, None]
        for force in (None, np.array([True])):  # (under force control the curve is another)
            one = limits._one_film(m, lam, None, force)
            exact_one, residual, order = limits._curve_root(one[0], limits.INSTABILITY, one[1], one[2], one=True)
            table = m.loading.root_table(one[0].material, lam, residual, order, exact_one,
                                         limits._curve_key(limits.INSTABILITY, *one))
            q, err = table.charge_estimate(lam)
            d2 = limits.emi_boundary_sq(m, lam, force)
            eps = float(np.ravel(m.permittivity_F_per_m)[0])
            ok = np.isfinite(err) & np.isfinite(d2) & (d2 > 0)
            estimated += ok.sum()
            assert np.all(np.abs(eps * q[ok] - d2[ok]) <= err[ok] * d2[ok]), (model, force)
    assert estimated > 8000


def test_the_screened_instability_ratio_of_a_leg_is_nan_where_there_is_no_state():
    """limits.emi_ratio_least: nan where D is (no state), whatever the leg's shape; along a leg at one stretch
    (lam (1, designs)) it is the exact ratio at every sample; along others the exact ratio where it is least."""
    from degcli.core import limits

    n = 40
    m, spec = Design.load(SEED_CONFIG.parent / "uniaxial.toml").batch(n)
    rng = np.random.default_rng(5)
    lam_top = rng.uniform(2.0, 5.0, n)
    for lam in (lam_top[None, :], lam_top - (lam_top - 1.5) * np.linspace(0.0, 1.0, 9)[:, None]):
        D = rng.uniform(0.0, 3e-3, (9, n))
        D[0, :3] = 0.0
        D[4, ::5] = np.nan
        got = limits.emi_ratio_least(m, lam, D)
        exact = limits.emi_ratio(m, lam, D)
        assert np.array_equal(np.isnan(got), np.isnan(D))
        fine = ~np.isnan(D)
        if lam.shape[0] == 1:
            np.testing.assert_array_equal(got[fine], np.broadcast_to(exact, D.shape)[fine])
        else:
            np.testing.assert_allclose(got[fine], exact[fine], rtol=1e-9)
            least = np.nanargmin(np.where(fine, exact, np.nan), axis=0)
            cols = np.arange(n)
            np.testing.assert_array_equal(got[least, cols], exact[least, cols])


def test_a_screened_verdict_of_several_films_is_the_exact_one(monkeypatch):
    """Leg.screen finds a design's exact samples in groups of its own: where a curve's designs are several films
    (found by the exact search, where a part of one film would read its table), nothing is screened, and the
    verdict is the exact one bit for bit."""
    from degcli.core import verdict as V
    from degcli.core.cycles import run_cycle

    d = Design.load(SEED_CONFIG).replace(loading="uniaxial")
    rng = np.random.default_rng(23)
    n = 60
    first = np.arange(n) < 20
    values = {"cycle.lambda_m": rng.uniform(1.6, 6.0, n), "cycle.phi_in": rng.uniform(200.0, 6000.0, n),
              "material.mu.0": np.where(first, 29540.0, 40000.0), "cycle.lambda_min": np.where(first, 1.0, 1.5)}
    got = {}
    for screen in (True, False):
        monkeypatch.setattr(V, "SCREEN_LEGS", screen)
        got[screen] = verdict(run_cycle(*d.batch(n, values), "seed"))
    for a, b in zip(got[True].checks, got[False].checks, strict=True):
        assert (a.kind, a.where, a.limit) == (b.kind, b.where, b.limit)
        for x, y in ((a.bad, b.bad), (a.stretch, b.stretch), (a.charge_C, b.charge_C), (a.slack, b.slack)):
            assert np.array_equal(x, y, equal_nan=True), a.where

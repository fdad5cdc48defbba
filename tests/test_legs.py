"""Leg builders: every leg's work is a state-function difference, and legs compose into other cycles."""

from pathlib import Path

from degcli.design import Design

import numpy as np
import pytest

from degcli.core.legs import (
    charge_at_fixed_stretch,
    stretch_at_fixed_charge,
    stretch_at_fixed_true_field,
    stretch_at_fixed_voltage,
)

from conftest import make_membrane


def _dW(m, leg):
    return m.volume_m3 * (m.free_energy_density(leg.end_stretch, leg.end_displacement)
                          - m.free_energy_density(leg.start_stretch, leg.start_displacement))


def _quadrature(m, leg, lam_path, D_path):
    V0 = m.volume_m3[0]
    return (V0 * np.trapezoid(2 * m.nominal_stress(lam_path, D_path), lam_path),
            V0 * np.trapezoid(m.nominal_field(lam_path, D_path), D_path))


def test_constant_voltage_leg():
    m = make_membrane()
    leg = stretch_at_fixed_voltage("cv", m, 3.5, 2.0, 4000.0)
    assert np.allclose(leg.mechanical_work_J + leg.electrical_work_J, _dW(m, leg), rtol=1e-12, atol=0)
    lam = np.linspace(3.5, 2.0, 200001)
    mech, elec = _quadrature(m, leg, lam, m.displacement_at_voltage(lam, 4000.0))
    assert leg.mechanical_work_J[0] == pytest.approx(mech, rel=1e-8)
    assert leg.electrical_work_J[0] == pytest.approx(elec, rel=1e-8)


def test_constant_field_leg():
    m = make_membrane()
    E = 30e6
    leg = stretch_at_fixed_true_field("cf", m, 3.0, 1.5, E)
    assert np.allclose(leg.mechanical_work_J + leg.electrical_work_J, _dW(m, leg), rtol=1e-12, atol=0)
    lam = np.linspace(3.0, 1.5, 200001)
    mech, elec = _quadrature(m, leg, lam, m.permittivity_F_per_m * lam**2 * E)
    assert leg.mechanical_work_J[0] == pytest.approx(mech, rel=1e-8)
    assert leg.electrical_work_J[0] == pytest.approx(elec, rel=1e-8)
    assert np.allclose(m.true_field(leg.end_stretch, leg.end_displacement), E, rtol=1e-12, atol=0)


def test_a_two_battery_cycle_is_a_composition_of_legs():
    # charge from phi_in at lambda_m, relax at constant phi_out, discharge, stretch back: closes exactly
    m = make_membrane()
    lam_m, lam_1, phi_in, phi_out = 4.0, 2.5, 1000.0, 3000.0
    D_c = m.displacement_at_voltage(lam_m, phi_in)
    lam_2 = lam_m * (phi_in / phi_out) ** 0.25  # open-circuit relaxation up to phi_out
    legs = [
        stretch_at_fixed_charge("a->b", m, 1.0, lam_m, 0.0),
        charge_at_fixed_stretch("b->c", m, lam_m, 0.0, D_c),
        stretch_at_fixed_charge("c->d", m, lam_m, lam_2, D_c),
        stretch_at_fixed_voltage("d->e", m, lam_2, lam_1, phi_out),
        charge_at_fixed_stretch("e->f", m, lam_1, m.displacement_at_voltage(lam_1, phi_out), 0.0),
        stretch_at_fixed_charge("f->a", m, lam_1, 1.0, 0.0),
    ]
    for a, b in zip(legs, legs[1:] + legs[:1]):
        assert np.allclose(a.end_stretch, b.start_stretch, rtol=1e-12, atol=0) and np.allclose(a.end_displacement, b.start_displacement, rtol=1e-12, atol=0)
    mech = sum(leg.mechanical_work_J for leg in legs)
    elec = sum(leg.electrical_work_J for leg in legs)
    scale = sum(abs(leg.mechanical_work_J) + abs(leg.electrical_work_J) for leg in legs)
    assert abs((mech + elec) / scale)[0] < 1e-12
    assert -elec[0] > 0  # it harvests


@pytest.mark.parametrize("c", [None, 1.0, 2.0, 3.5])
def test_a_relaxation_along_known_crossings_matches_the_general_walk(c):
    """The relaxation's whole-array paths (one curve to the bottom, or a pure-shear strip's two tensions taking
    turns at lambda1 = lambda2, from d' or from a top already beyond a limit) give what the corner-by-corner
    walk gives on the same scan."""
    from degcli.core import legs
    from degcli.design import Design

    design = Design.load(Path(__file__).parents[1] / "configs" / "vhb4910.toml")  # c None: equal-biaxial
    design = design if c is None else design.replace(loading="pure_shear", transverse_stretch=c)
    g1, g2 = np.meshgrid(np.linspace(1.5, 6.0, 24), np.linspace(300.0, 9000.0, 24))
    m, spec = design.batch(g1.size, {"cycle.lambda_m": g1.ravel(), "cycle.phi_in": g2.ravel()})
    D_top = m.displacement_at_voltage(spec.lambda_m, spec.phi_in_V)
    lam_min = spec.lambda_min * np.ones(g1.size)
    relax = legs.relax_along_boundary(m, spec.bounds, spec.lambda_m, D_top, lam_min, refine=False)
    G = legs.DEFAULT_SCAN_POINTS
    nodes = spec.lambda_m - (spec.lambda_m - lam_min) * np.linspace(0.0, 1.0, G)[:, None]
    raw = legs._curves_sq(m, spec.bounds, nodes)
    d_lam, event, outside, mech, elec, _ = legs._relax_corner_by_corner(m, spec.bounds, spec.lambda_m, D_top,
                                                                         lam_min, nodes, raw, 1e-13)
    V0 = m.volume_m3
    crossed = (relax.d_prime_stretch > (c or np.inf)) & ((c or 0.0) > lam_min) & (relax.event >= 0)
    assert crossed.sum() >= (10 if c is not None and c > lam_min.max() else 0)  # turns at lambda1 = lambda2
    assert relax.started_outside.sum() >= 10  # and tops already beyond a limit, discharged there at once
    np.testing.assert_allclose(relax.d_prime_stretch, d_lam, rtol=1e-12)
    np.testing.assert_array_equal(relax.event, event)
    for k, leg in enumerate((relax.open_circuit, relax.boundary)):
        scale = np.abs(leg.mechanical_work_J).max()
        np.testing.assert_allclose(leg.mechanical_work_J, V0 * mech[k], rtol=0, atol=1e-11 * scale)
        np.testing.assert_allclose(leg.electrical_work_J, V0 * elec[k], rtol=0, atol=1e-11 * scale)


@pytest.mark.parametrize("neo_hookean, case", [
    # the breakdown curve passes under the corner where the two tensions meet, over a window narrower than the
    # scan: from d', and from a top already beyond a limit
    (False, dict(transverse_stretch=2.3344361182512077, mechanical_control="force", lambda_m=3.2065311423495615,
                 lambda_min=2.3251753579071, phi_in=5416.985496180867, breakdown_safety=1.0438576945640237)),
    (True, dict(transverse_stretch=2.2284094311409057, lambda_m=6.523619404216868, lambda_min=1.299079835308299,
                phi_in=8890.985876778668, min_stress=34.210699162386945)),
])
def test_a_limit_passing_under_the_tensions_crossing_is_not_stepped_over(tmp_path, neo_hookean, case):
    """The relaxation's result does not depend on its scan: the default scan gives what a scan 32 times finer
    gives, where a third curve dips under the corner of the two tensions between two scan nodes."""
    from conftest import write_seed_config

    from degcli.core import legs
    from degcli.design import Design

    edits = [('model = "ogden"', 'model = "neo_hookean"'), ('mu = ["29.54 kPa"]', 'mu = "24 kPa"'),
             ("alpha = [1.615]", "")] if neo_hookean else []
    d = Design.load(write_seed_config(tmp_path, "film", edits)).replace(loading="pure_shear", **case)
    m, spec = d.batch()
    D_top = m.displacement_at_voltage(spec.lambda_m, spec.phi_in_V)
    bottom = spec.lambda_min * np.ones(1)
    coarse = legs.relax_along_boundary(m, spec.bounds, spec.lambda_m, D_top, bottom)
    fine = legs.relax_along_boundary(m, spec.bounds, spec.lambda_m, D_top, bottom, scan_points=1025)
    for a, b in ((coarse.open_circuit, fine.open_circuit), (coarse.boundary, fine.boundary)):
        np.testing.assert_allclose(a.mechanical_work_J, b.mechanical_work_J, rtol=1e-10)
        np.testing.assert_allclose(a.electrical_work_J, b.electrical_work_J, rtol=1e-10)


@pytest.mark.parametrize("where", ["between two nodes", "between d' and the first node"])
def test_a_limit_dipping_under_the_followed_curve_after_d_prime_is_not_stepped_over(where):
    """After d' the path follows the loss of tension; a breakdown law with a narrow dip between two scan nodes
    (or between d' and the first node below it) brings the breakdown curve under it there. The path follows the
    breakdown curve through the dip (the charge drawn off is not put back), as a scan 32 times finer has it: its
    harvest, and no state of the edge beyond breakdown."""
    from dataclasses import replace

    from degcli.core import legs, limits
    from degcli.core.breakdown import BreakdownFit
    from degcli.design import Design

    d = Design.load(Path(__file__).resolve().parents[1] / "configs" / "vhb4910.toml").replace(phi_in="3 kV")
    m, spec = d.batch()
    D_top = m.displacement_at_voltage(spec.lambda_m, spec.phi_in_V)
    bottom = spec.lambda_min * np.ones(1)
    plain = legs.relax_along_boundary(m, spec.bounds, spec.lambda_m, D_top, bottom)
    nodes = spec.lambda_m[0] - (spec.lambda_m[0] - bottom[0]) * np.linspace(0.0, 1.0, legs.DEFAULT_SCAN_POINTS)
    below = nodes[nodes < plain.d_prime_stretch[0]]
    # a dip of E_B between two nodes, deep enough to cross the tension curve
    u0 = 0.5 * (below[2] + below[3]) if where == "between two nodes" else 0.5 * (plain.d_prime_stretch[0] + below[0])
    D_T = np.sqrt(limits.tension_boundary_sq(m, np.array([u0]), spec.min_stress_Pa)[0])
    E_T = float(D_T / (m.permittivity_F_per_m[0] * u0 * u0)) / 1e6  # [MV/m]
    k = 3.0 * E_T / (0.5 * (below[2] - below[3])) ** 2
    dipped = replace(m, breakdown=BreakdownFit(np.array([[k, -2 * k * u0, k * u0 * u0 + 0.7 * E_T]]) * 1e6, (1.0, 6.0)))
    coarse = legs.relax_along_boundary(dipped, spec.bounds, spec.lambda_m, D_top, bottom)
    fine = legs.relax_along_boundary(dipped, spec.bounds, spec.lambda_m, D_top, bottom, scan_points=1025)
    assert coarse.boundary.electrical_work_J[0] != pytest.approx(plain.boundary.electrical_work_J[0], rel=1e-3)
    # (the charge is held from the dip's lowest point on, which the corner-by-corner walk places to about 1e-6)
    for a, b in ((coarse.open_circuit, fine.open_circuit), (coarse.boundary, fine.boundary)):
        np.testing.assert_allclose(a.mechanical_work_J, b.mechanical_work_J, rtol=1e-5)
        np.testing.assert_allclose(a.electrical_work_J, b.electrical_work_J, rtol=1e-5)
    lam, D = coarse.boundary.sample(2001)
    ratio = limits.breakdown_ratio(dipped, lam[:-1, 0], D[:-1, 0], spec.breakdown_safety)
    assert ratio.min() >= 1.0 - 1e-9


@pytest.mark.parametrize("mode", ["equibiaxial", "pure_shear", "uniaxial"])
def test_designs_that_share_their_scan_get_what_they_get_unshared(mode, monkeypatch):
    """A grid's designs that differ in their charge alone scan the same curves at the same stretches: the
    relaxation evaluates them once per scan, and every design gets exactly what it gets when each scan is its
    own (per-design bounds and transverse stretches split the groups)."""
    from degcli.core import legs
    from degcli.design import Design

    design = Design.load(Path(__file__).parents[1] / "configs" / "vhb4910.toml").replace(loading=mode, phi_out="4 kV")
    if mode == "pure_shear":
        design = design.replace(transverse_stretch=1.7)
    g1, g2, g3 = np.meshgrid(np.linspace(2.0, 5.5, 6), np.linspace(300.0, 7000.0, 16), [0.0, 3e3], indexing="ij")
    values = {"cycle.lambda_m": g1.ravel(), "cycle.phi_in": g2.ravel(), "cycle.min_stress": g3.ravel()}
    if mode == "pure_shear":
        values["cycle.transverse_stretch"] = np.where(g3.ravel() > 0, 1.7, 2.4)
    m, spec = design.batch(g1.size, values)
    D_top = m.displacement_at_voltage(spec.lambda_m, spec.phi_in_V)
    lam_min = spec.lambda_min * np.ones(g1.size)
    first, inverse = legs._shared_scan(m, spec.bounds, spec.lambda_m, lam_min)
    assert first.size == 12  # six tops, two sets of bounds (and transverse stretches)
    np.testing.assert_array_equal(spec.lambda_m[first][inverse], spec.lambda_m)
    np.testing.assert_array_equal(spec.bounds.min_stress_Pa[first][inverse], spec.bounds.min_stress_Pa)
    shared = legs.relax_along_boundary(m, spec.bounds, spec.lambda_m, D_top, lam_min)
    monkeypatch.setattr(legs, "SHARED_SCAN_MIN", 10 ** 9)
    assert legs._shared_scan(m, spec.bounds, spec.lambda_m, lam_min) is None
    m2, spec2 = design.batch(g1.size, values)  # (a film of its own: nothing remembered from the other run)
    alone = legs.relax_along_boundary(m2, spec2.bounds, spec.lambda_m, D_top, lam_min)
    for f in ("d_prime_stretch", "d_prime_displacement", "event", "started_outside"):
        np.testing.assert_array_equal(getattr(shared, f), getattr(alone, f))
    for a, b in ((shared.open_circuit, alone.open_circuit), (shared.boundary, alone.boundary)):
        np.testing.assert_array_equal(a.mechanical_work_J, b.mechanical_work_J)
        np.testing.assert_array_equal(a.electrical_work_J, b.electrical_work_J)
        for x, y in zip(a.sample(16), b.sample(16)):
            np.testing.assert_array_equal(x, y)
    assert (shared.event >= 0).sum() > 20 and len(set(shared.event.tolist())) >= 2  # (tension, output voltage)


@pytest.mark.parametrize("config, values, screened", [
    ("vhb4910.toml", {"loading": "uniaxial"}, 0.5),
    # (legs of no length: relaxed to lambda_min = 1.5 holding the charge; paths that reach no charge, or take
    # turns on the output voltage's curve, which has no table: exact)
    ("uniaxial.toml", {}, 0.0),
    ("vhb4910.toml", {"loading": "uniaxial", "min_stress": "2 kPa"}, 0.0),
    ("vhb4910.toml", {"loading": "uniaxial", "phi_out": "3 kV"}, 0.0),
])
def test_a_screened_boundary_path_is_the_exact_one_within_its_bound(config, values, screened):
    """legs.screened_boundary_path: every displacement within its error bound of boundary_path's, those it gives
    as exact (error 0) and its exact(rows, cols) bit for bit boundary_path's; most designs screened where their
    paths follow one curve with a table (a free width's) to the bottom."""
    from degcli.core.cycles import run_cycle

    design = Design.load(Path(__file__).parents[1] / "configs" / config)
    if values:
        design = design.replace(**values)
    rng = np.random.default_rng(2)
    n = 300
    m, spec = design.batch(n, {"cycle.lambda_m": rng.uniform(1.6, 6.0, n), "cycle.phi_in": rng.uniform(200.0, 6000.0, n)})
    r = run_cycle(m, spec, "seed")
    leg = r.legs[3]
    assert leg.screen is not None
    lam, D, error, exact = leg.screen(32, None)
    lam_x, D_x = leg.sample(32, None)
    np.testing.assert_array_equal(lam, lam_x)
    fine = np.isfinite(D_x)
    assert np.all(np.abs(D[fine] - D_x[fine]) <= error[fine] * D_x[fine])
    zero = error == 0
    np.testing.assert_array_equal(D[zero & fine], D_x[zero & fine])
    assert (error > 0).any(axis=0).mean() >= screened
    rows, cols = rng.integers(0, 32, 500), rng.integers(0, n, 500)
    np.testing.assert_array_equal(exact(rows, cols), D_x[rows, cols])

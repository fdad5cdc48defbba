"""Electromechanics: stress and field are the derivatives of the free energy; capacitance and breakdown."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from degcli.core import limits
from degcli.core.breakdown import BreakdownFit

from conftest import make_membrane


@settings(max_examples=60, deadline=None)
@given(lam=st.floats(1.0, 5.0), D=st.floats(0.0, 0.05),
       model=st.sampled_from(["ogden", "neo_hookean", "gent"]))
def test_stress_and_field_are_free_energy_derivatives(lam, D, model):
    params = {"ogden": None, "neo_hookean": {"mu": 2e4}, "gent": {"mu": 2e4, "Jlim": 200.0}}[model]
    m = make_membrane(model, params)
    hl, hd = 1e-6 * lam, 1e-6 * max(D, 1e-4)
    W = m.free_energy_density
    s_fd = (W(lam + hl, D) - W(lam - hl, D)) / (2 * hl) / 2
    e_fd = (W(lam, D + hd) - W(lam, D - hd)) / (2 * hd)
    scale = abs(m.material.stress(lam)) + D**2 / (m.permittivity_F_per_m * lam**5) + 1.0
    assert np.allclose(m.nominal_stress(lam, D), s_fd, rtol=1e-6, atol=1e-7 * scale)
    rounding = 1e3 * np.finfo(float).eps * np.abs(W(lam, D + hd)) / hd  # cancellation in the difference
    assert np.allclose(m.nominal_field(lam, D), e_fd, rtol=1e-6, atol=rounding)


def test_fields_voltage_and_capacitance(seed_membrane):
    m = seed_membrane
    lam, phi = 4.0, 1000.0
    D = m.displacement_at_voltage(lam, phi)
    assert np.allclose(m.voltage(lam, D), phi, rtol=1e-12, atol=0)
    assert np.allclose(m.charge(D), m.capacitance(lam) * phi, rtol=1e-12, atol=0)
    assert np.allclose(m.true_field(lam, D), phi * lam**2 / 1e-3, rtol=1e-12, atol=0)   # true field = phi lam^2 / L3
    assert np.allclose(m.nominal_field(lam, D), phi / 1e-3, rtol=1e-12, atol=0)          # nominal field = phi / L3


def test_seed_breakdown_fit_and_its_exact_integral():
    fit = BreakdownFit(np.array([-0.16667, 2.5257, 9.7024, 16.4]) * 1e6)
    assert np.isclose(fit.field(1.0), (-0.16667 + 2.5257 + 9.7024 + 16.4) * 1e6, rtol=1e-12, atol=0)
    lam = np.linspace(1.0, 4.0, 200001)
    numeric = np.trapezoid(fit.field(lam) ** 2 / lam, lam)
    exact = fit.square_over_stretch_antiderivative(4.0) - fit.square_over_stretch_antiderivative(1.0)
    assert np.isclose(exact, numeric, rtol=1e-9, atol=0)
    h = 1e-6
    assert np.isclose(fit.derivative(2.0), (fit.field(2 + h) - fit.field(2 - h)) / (2 * h), rtol=1e-7, atol=0)


def test_breakdown_boundary_in_stress_plane_is_seed_eq_20(seed_membrane):
    m = seed_membrane
    lam = np.linspace(1, 4, 7)
    D_B = np.sqrt(limits.breakdown_boundary_sq(m, lam))
    assert np.allclose(m.nominal_stress(lam, D_B), limits.breakdown_stress(m, lam), rtol=1e-12, atol=0)
    assert np.allclose(m.true_field(lam, D_B), m.breakdown.field(lam))


def test_tension_boundary_has_zero_stress(seed_membrane):
    m = seed_membrane
    lam = np.linspace(1.01, 4, 7)
    D_T = np.sqrt(limits.tension_boundary_sq(m, lam))
    assert np.allclose(m.nominal_stress(lam, D_T), 0.0, atol=1e-8)


def test_boundary_derivatives_match_finite_differences(seed_membrane):
    m = seed_membrane
    h = 1e-6
    for f, df in ((limits.tension_boundary_sq, limits.tension_boundary_sq_derivative),
                  (limits.breakdown_boundary_sq, limits.breakdown_boundary_sq_derivative)):
        for lam in (1.3, 2.7, 3.9):
            assert np.allclose(df(m, lam), (f(m, lam + h) - f(m, lam - h)) / (2 * h), rtol=1e-6, atol=0)
    phi = np.array([5000.0])
    for lam in (1.3, 2.7):
        fd = (limits.output_voltage_boundary_sq(m, lam + h, phi) - limits.output_voltage_boundary_sq(m, lam - h, phi)) / (2 * h)
        assert np.allclose(limits.output_voltage_boundary_sq_derivative(m, lam, phi), fd, rtol=1e-6, atol=0)


def test_a_subset_of_one_film_is_that_film_and_of_one_set_of_bounds_those_bounds():
    """What a batch finds of itself (one film; every design under the same bounds) a subset taken of it keeps,
    and a subset of no design does not; a batch of several films or bounds is found anew in each subset."""
    from degcli.core.legs import BoundaryLimits

    m = make_membrane(n=6)
    one = m.one_film()
    assert one is not None
    assert m.take(np.array([4, 1])).one_film() is one and m.take(np.arange(6) > 3).one_film() is one
    for none in (np.array([], int), np.zeros(6, bool), slice(0, 0)):  # (not passed on to no design)
        assert "_one_film" not in m.take(none).__dict__
    two = make_membrane(n=3)
    two = two.take(np.array([0, 1, 2]))
    object.__setattr__(two, "permittivity_F_per_m", np.array([1e-11, 1e-11, 2e-11]))
    assert two.one_film() is None and two.take(np.array([0, 1])).one_film() is not None
    b = BoundaryLimits(np.full(5, 1e3), np.ones(5), np.full(5, np.nan))
    u = limits.uniform_bounds(b)
    assert (u.min_stress_Pa, u.breakdown_safety) == (1e3, 1.0) and np.isnan(u.output_voltage_V)
    assert limits.uniform_bounds(b.take(np.array([3]))) is u
    for none in (np.array([], int), np.zeros(5, bool), slice(0, 0)):
        assert limits.uniform_bounds(b.take(none)) is None
    mixed = BoundaryLimits(np.array([0.0, 1e3, 1e3]), np.ones(3), np.full(3, np.nan))
    assert limits.uniform_bounds(mixed) is None
    assert limits.uniform_bounds(mixed.take(np.array([1, 2]))).min_stress_Pa == 1e3


def test_a_specs_bounds_are_read_anew_after_its_arrays_change():
    """A spec's bounds are a new object each time: a caller who changes the spec's arrays in place gets curves
    of the new bounds (what was found of the old ones is not kept on the spec)."""
    from pathlib import Path

    from degcli.design import Design

    d = Design.load(Path(__file__).parents[1] / "configs" / "uniaxial.toml")
    n = 8
    m, spec = d.batch(n, {"cycle.lambda_m": np.linspace(3.0, 4.5, n)})
    lam = np.linspace(1.5, 4.5, 5)[:, None] * np.ones(n)
    before = limits.curves_sq(m, spec.bounds, lam)
    spec.min_stress_Pa[::2] = 5e3
    spec.phi_out_V[1::2] = 4e3
    after = limits.curves_sq(m, spec.bounds, lam)
    m2, spec2 = d.batch(n, {"cycle.lambda_m": np.linspace(3.0, 4.5, n), "cycle.min_stress": spec.min_stress_Pa,
                            "cycle.phi_out": spec.phi_out_V})
    np.testing.assert_array_equal(after, limits.curves_sq(m2, spec2.bounds, lam))
    assert not np.array_equal(after, before)

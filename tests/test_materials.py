"""Material models: stress is half the stretch derivative of the strain energy, for every model."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from degcli.core import materials
from degcli.core.materials import MODELS, Hyperelastic

stretches = st.floats(1.0, 4.0)


def _params(model, draw_a, draw_b):
    if model == "ogden":
        return {"mu": np.array([draw_a, 0.3 * draw_a]), "alpha": np.array([1.0 + draw_b, -0.5 - draw_b])}
    if model == "gent":
        return {"mu": draw_a, "Jlim": 60.0 + 100 * draw_b}
    return {"mu": draw_a}


@settings(max_examples=60, deadline=None)
@given(lam=stretches, model=st.sampled_from(sorted(MODELS)), a=st.floats(1e3, 1e6), b=st.floats(0.0, 2.0))
def test_stress_is_half_energy_derivative(lam, model, a, b):
    params = _params(model, a, b)
    if model == "ogden":
        params["mu"][1] = -params["mu"][1]  # mu_k alpha_k > 0 for both terms
    m = Hyperelastic(model, params)
    h = 1e-6 * lam
    fd = (m.strain_energy(lam + h) - m.strain_energy(lam - h)) / (2 * h) / 2
    assert np.isclose(m.stress(lam), fd, rtol=1e-6, atol=1e-9 * a)
    fd2 = (m.stress(lam + h) - m.stress(lam - h)) / (2 * h)
    assert np.isclose(m.stress_derivative(lam), fd2, rtol=1e-6, atol=1e-9 * a)


def test_relaxed_state_has_no_energy_or_stress():
    for model, p in (("ogden", {"mu": [29.54e3], "alpha": [1.615]}), ("neo_hookean", {"mu": 1e4}),
                     ("gent", {"mu": 1e4, "Jlim": 100.0})):
        m = Hyperelastic(model, p)
        assert abs(m.strain_energy(1.0)) < 1e-12 and abs(m.stress(1.0)) < 1e-12


def test_small_strain_shear_modulus():
    # equal-biaxial small strain: s ~ 6 G (lam - 1)
    for model, p in (("ogden", {"mu": [29.54e3], "alpha": [1.615]}), ("neo_hookean", {"mu": 1e4}),
                     ("gent", {"mu": 1e4, "Jlim": 100.0})):
        m = Hyperelastic(model, p)
        e = 1e-6
        assert np.isclose(m.stress(1 + e) / (6 * e), m.shear_modulus(), rtol=1e-4)
    # the seed's convention: G = mu alpha / 2, not mu
    assert np.isclose(materials.ogden_shear_modulus([29.54e3], [1.615]), 29.54e3 * 1.615 / 2)


def test_ogden_with_alpha_two_is_neo_hookean():
    lam = np.linspace(1, 5, 9)
    og = Hyperelastic("ogden", {"mu": [1e4], "alpha": [2.0]})
    nh = Hyperelastic("neo_hookean", {"mu": 1e4})
    assert np.allclose(og.stress(lam), nh.stress(lam)) and np.allclose(og.strain_energy(lam), nh.strain_energy(lam))


def test_gent_locking_stretch():
    lock = materials.gent_locking_stretch(50.0)
    assert np.isclose(2 * lock**2 + lock**-4 - 3, 50.0)


def test_batch_parameters_broadcast_against_stretch_grid():
    mu = np.array([[1e4], [2e4], [3e4]])
    alpha = np.array([[1.5], [1.5], [1.5]])
    lam = np.linspace(1, 3, 5)[:, None] * np.ones(3)  # (5 stretches, 3 designs)
    s = materials.ogden_stress(lam, mu, alpha)
    assert s.shape == (5, 3)
    assert np.allclose(s[:, 1], 2 * s[:, 0])

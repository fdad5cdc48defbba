import numpy as np

from degcli.core.roots import find_root


def test_many_roots_at_once():
    c = np.linspace(0.5, 3.0, 101)

    def f(x, idx):
        return x**3 - c[idx]

    r = find_root(f, np.zeros_like(c), np.full_like(c, 2.0), xtol=1e-14)
    assert np.allclose(r, np.cbrt(c), atol=1e-13, rtol=0)


def test_root_with_a_kink_and_exact_end_zero():
    def f(x, idx):
        return np.minimum(x - 1.0, 0.25 * (x - 1.0))

    r = find_root(f, np.array([0.0, 1.0]), np.array([3.0, 2.0]))
    assert np.allclose(r, 1.0, atol=1e-13)

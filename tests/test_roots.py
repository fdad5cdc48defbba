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


def test_past_returns_the_first_point_found_beyond_the_crossing():
    """past=True: the end of the last bracket where f <= 0, within the tolerance of the root (what the edge's
    corner search needs: the next piece starts where the mode has been left, whatever the rounding at the tie)."""
    rng = np.random.default_rng(3)
    r0 = rng.uniform(0.05, 0.95, 200)
    steep = rng.choice([1.0, 1e4], 200)

    def f(x, idx):
        return steep[idx] * (r0[idx] - x) ** 3 + 1e-3 * (r0[idx] - x)

    for past in (False, True):
        x = find_root(f, np.zeros(200), np.ones(200), xtol=1e-10, past=past)
        assert np.all(np.abs(x - r0) <= 3e-10)
        if past:
            assert np.all(f(x, np.arange(200)) <= 0)

"""The core's array helpers equal the numpy operations they stand in for."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import array_shapes, arrays

from degcli.core.arrays import first_true


@settings(max_examples=300, deadline=None)
@given(arrays(bool, array_shapes(min_dims=1, max_dims=3, min_side=1, max_side=9), elements=st.booleans()))
def test_first_true_is_argmax_along_the_first_axis(mask):
    got = first_true(mask)
    assert got.shape == np.argmax(mask, axis=0).shape
    assert np.array_equal(got, np.argmax(mask, axis=0))


def test_first_true_of_a_scan():
    rng = np.random.default_rng(3)
    for p in (0.0, 0.002, 0.05, 0.5, 1.0):
        mask = rng.random((64, 5000)) < p
        assert np.array_equal(first_true(mask), np.argmax(mask, axis=0))
    assert np.array_equal(first_true(np.zeros((3, 4), bool)), np.zeros(4, int))
    late = np.zeros((10, 2), bool)
    late[9, 1] = True
    assert first_true(late).tolist() == [0, 9]


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 40).flatmap(lambda n: st.lists(
    arrays(float, n, elements=st.sampled_from([1.0, 2.0, -0.5, 3.25, np.nan, np.inf])), min_size=1, max_size=3)))
def test_distinct_groups_the_designs_by_their_values(columns):
    from degcli.core.arrays import distinct

    first, inverse = distinct(columns)
    n = columns[0].size
    assert inverse.shape == (n,) and first.size == np.unique(inverse).size
    # every design reads a representative with its own values (every nan the same value)
    for c in columns:
        np.testing.assert_array_equal(c[first][inverse], c)
    # each group's representative is its first design, and two groups never share their values
    assert np.array_equal(first[inverse[first]], first)
    assert all(first[inverse[i]] <= i for i in range(n))
    keys = {tuple(-99.0 if np.isnan(c[i]) else float(c[i]) for c in columns) for i in first}
    assert len(keys) == first.size


@settings(max_examples=200, deadline=None)
@given(arrays(float, array_shapes(min_dims=1, max_dims=3, min_side=1, max_side=9),
              elements=st.floats(allow_nan=True, allow_infinity=True, width=64)), st.sampled_from([1, 3, 200]))
def test_running_reductions_are_numpys(x, columns):
    from degcli.core import arrays

    x = np.tile(x, (1,) * (x.ndim - 1) + (columns,)) if x.ndim > 1 else x  # (both sides of ROWS_FROM)
    np.testing.assert_array_equal(arrays.running_min(x), np.minimum.accumulate(x, axis=0))
    b = x > 0.5
    got = arrays.running_sum(b)
    assert got.dtype == np.cumsum(b, axis=0).dtype
    np.testing.assert_array_equal(got, np.cumsum(b, axis=0))


@settings(max_examples=300, deadline=None)
@given(arrays(float, array_shapes(min_dims=1, max_dims=3, min_side=1, max_side=9),
              elements=st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                                 st.sampled_from([0.0, -0.0, 5e-324, -1e308, 1e308]))))
def test_sum_last_is_numpys_sum_bit_for_bit(x):
    from degcli.core.arrays import sum_last

    with np.errstate(all="ignore"):
        got, want = sum_last(x), np.sum(x, axis=-1)
    assert np.shape(got) == np.shape(want) and type(got) is type(want)
    assert np.array_equal(got, want, equal_nan=True)
    assert np.array_equal(np.signbit(got), np.signbit(want))  # (a sum of -0.0 alone is +0.0, as numpy's)

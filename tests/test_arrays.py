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

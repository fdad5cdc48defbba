"""Array operations numpy does slowly on the shapes the core has: stacks whose leading axis is short and
whose last axis holds the designs."""

from __future__ import annotations

import numpy as np


def first_true(mask) -> np.ndarray:
    """``np.argmax(mask, axis=0)`` of a boolean array: the index of the first True along axis 0, 0 where there
    is none. numpy's argmax along a leading axis moves that axis last first (a strided pass per design), about
    five times slower than this pass over the rows, which stops once every design has met its first True."""
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim < 2 or mask.shape[0] < 2:
        return np.argmax(mask, axis=0)
    searching = mask.any(axis=0)  # (a design with no True at all: 0, as argmax)
    out = np.zeros(mask.shape[1:], dtype=np.intp)
    np.greater(searching, mask[0], out=searching)  # still before its first True
    for row in mask[1:]:
        if not searching.any():
            break
        out += searching
        np.greater(searching, row, out=searching)
    return out

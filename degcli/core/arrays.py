"""Array operations numpy does slowly on the shapes the core has: stacks whose leading axis is short and
whose last axis holds the designs."""

from __future__ import annotations

import numpy as np


def first_true(mask) -> np.ndarray:
    """``np.argmax(mask, axis=0)`` of a boolean array: the index of the first True along axis 0, 0 where there
    is none. numpy's argmax along a leading axis moves that axis last first (a strided pass per design), about
    five times slower than this pass over the rows, which stops once every design has met its first True."""
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim < 2 or mask.shape[0] < 2 or mask[0].size < ROWS_FROM:  # (a few designs: numpy's pass is short)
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


def sum_last(x) -> np.ndarray:
    """``np.sum(x, axis=-1)``, bit for bit: a short last axis (a film's branches, a model's terms) added slice by
    slice in numpy's order (below 8 entries its sum is one running total), 3-10 times faster than numpy's
    reduction, which pays per row of so short an axis."""
    x = np.asarray(x)
    if not 0 < x.shape[-1] < 8 or x.dtype != np.float64:
        return np.sum(x, axis=-1)
    acc = 0.0 + x[..., 0]  # (numpy's running total starts at +0.0: a sum of -0.0 alone is +0.0)
    for i in range(1, x.shape[-1]):
        acc = acc + x[..., i]
    return acc


def per_design(x, n: int, dtype=float) -> np.ndarray:
    """``x * np.ones(n, dtype)``, bit for bit (x times 1 is x): a scalar or an array of 1 or n values as a new array
    (n,), without numpy's ones and the product (a third of the time, on the few designs of one run)."""
    x = np.asarray(x)
    if x.ndim <= 1 and x.size in (1, n) and x.dtype.kind in "fiub":
        out = np.empty(n, dtype)
        out[...] = x
        return out
    return x * np.ones(n, dtype)


def holds_designs(*arrays) -> bool:
    """Whether a subset taken of a batch holds any design: none of its arrays is empty (an index of no design,
    whether an empty array, an all-False mask or an empty slice, leaves the per-design arrays empty)."""
    return all(np.size(x) > 0 for x in arrays)


#: the designs (entries per row) from which a pass over the rows beats numpy's running reductions along axis 0
#: (which step down each column with a stride of a row: 40 times slower on a sweep's chunk)
ROWS_FROM = 128


def running_min(x) -> np.ndarray:
    """``np.minimum.accumulate(x, axis=0)``: the least so far along the leading axis (nan carried on, as numpy's)."""
    x = np.asarray(x)
    if x.ndim < 2 or x.shape[0] < 2 or x[0].size < ROWS_FROM:
        return np.minimum.accumulate(x, axis=0)
    out = np.empty_like(x)
    out[0] = x[0]
    for k in range(1, x.shape[0]):
        np.minimum(out[k - 1], x[k], out=out[k])
    return out


def running_sum(x) -> np.ndarray:
    """``np.cumsum(x, axis=0)``: the sum so far along the leading axis (in numpy's result type)."""
    x = np.asarray(x)
    if x.ndim < 2 or x.shape[0] < 2 or x[0].size < ROWS_FROM:
        return np.cumsum(x, axis=0)
    out = np.empty(x.shape, dtype=np.cumsum(x[:1, :1], axis=0).dtype)
    out[0] = x[0]
    for k in range(1, x.shape[0]):
        np.add(out[k - 1], x[k], out=out[k])
    return out


def distinct(columns) -> tuple[np.ndarray, np.ndarray]:
    """(the index of the first design with each distinct tuple of values, each design's tuple among them) of
    per-design values ``columns`` (each an array (n,)), so that what is a function of those values alone is
    computed once per tuple: ``out[..., inverse]`` of what the designs ``first`` give. Every nan is the same value
    (a value that is absent, such as no output voltage)."""
    keys = []
    for c in columns:
        c = np.asarray(c, dtype=float)
        nan = np.isnan(c)
        keys += [np.where(nan, 0.0, c), nan] if nan.any() else [c]
    keys = np.stack(keys, axis=1)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return first, inverse.reshape(-1)

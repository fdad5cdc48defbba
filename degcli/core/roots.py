"""Vectorised bracketing root finder (Chandrupatla's method).

Solves many independent scalar problems ``f(x) = 0`` at once, each bracketed by
``[a, b]`` with ``f(a) f(b) <= 0``. Chandrupatla's method (inverse quadratic
interpolation guarded by bisection) converges superlinearly and never leaves the
bracket; converged problems drop out of the active set, so the cost follows the
slowest problems only.

Reference: T. R. Chandrupatla, Adv. Eng. Software 28 (1997) 145-149.
"""

from __future__ import annotations

import numpy as np

_EPS = np.finfo(float).eps


def find_root(f, a, b, fa=None, fb=None, xtol=1e-13, maxiter=100, past=False):
    """Roots of ``f(x, idx)`` bracketed by ``[a, b]``, for arrays of problems.

    f: callable ``f(x, idx) -> array``, evaluating problem(s) ``idx`` (integer indices
       into the batch) at points ``x`` of the same shape.
    a, b: bracket ends (arrays, shape (n,)).
    fa, fb: f at the ends, when already known.
    xtol: absolute tolerance in x [same unit as x].
    past: return the end of the last bracket where f <= 0 (the first point found past a
       crossing from f > 0), not the end where |f| is least.

    Returns the roots, shape (n,). Where an end is an exact zero it is returned.
    """
    a = np.array(a, dtype=float, copy=True).ravel()
    b = np.array(b, dtype=float, copy=True).ravel()
    n = a.size
    idx_all = np.arange(n)
    fa = f(a, idx_all) if fa is None else np.array(fa, dtype=float, copy=True).ravel()
    fb = f(b, idx_all) if fb is None else np.array(fb, dtype=float, copy=True).ravel()
    root = np.where(np.abs(fa) <= np.abs(fb), a, b)
    if n == 0:
        return root

    # state: a is the newest point, b the other end of the bracket, c the previous a
    c = b.copy()
    fc = fb.copy()
    t = np.full(n, 0.5)
    active = np.flatnonzero((fa != 0) & (fb != 0))
    a, b, c, fa, fb, fc, t = (v[active] for v in (a, b, c, fa, fb, fc, t))
    for _ in range(maxiter):
        if active.size == 0:
            break
        xt = a + t * (b - a)
        ft = f(xt, active)
        same = np.sign(ft) == np.sign(fa)
        c = np.where(same, a, b)
        fc = np.where(same, fa, fb)
        b = np.where(same, b, a)
        fb = np.where(same, fb, fa)
        a, fa = xt, ft

        use_a = np.abs(fa) < np.abs(fb)
        xm = np.where(use_a, a, b)
        fm = np.where(use_a, fa, fb)
        root[active] = np.where(fa <= 0, a, b) if past else xm
        tol = 2.0 * _EPS * np.abs(xm) + xtol
        with np.errstate(divide="ignore", invalid="ignore"):
            tlim = tol / np.abs(b - c)
            done = (tlim > 0.5) | (fm == 0) | ~np.isfinite(tlim)
            xi = (a - b) / (c - b)
            ph = (fa - fb) / (fc - fb)
            iqi = (ph**2 < xi) & ((1.0 - ph) ** 2 < 1.0 - xi)
            t_iqi = fa / (fb - fa) * fc / (fb - fc) + (c - a) / (b - a) * fa / (fc - fa) * fb / (fc - fb)
        t = np.where(iqi, t_iqi, 0.5)
        t = np.clip(t, tlim, 1.0 - tlim)
        t = np.where(np.isfinite(t), t, 0.5)

        keep = ~done
        active = active[keep]
        a, b, c, fa, fb, fc, t = (v[keep] for v in (a, b, c, fa, fb, fc, t))
    return root


def peak_and_fold(slope, grid, value) -> list[float]:
    """The first local maximum of a function on a scan ``grid`` (its ``slope`` falls through zero) and the
    local minimum after it (the slope rises through zero again), each refined to rounding by
    :func:`find_root` on the slope, with ``value`` there: [peak, value(peak), fold, value(fold)], nan where
    there is none. ``slope(x, idx)``: the derivative (or anything of its sign) at points x; ``value(x)``:
    the quantity reported at a stationary point (a float, or an array of one)."""
    grid = np.asarray(grid, float)
    d = slope(grid, None)
    out = [np.nan] * 4
    peak = np.flatnonzero((d[:-1] > 0) & (d[1:] <= 0))
    if peak.size:
        k = peak[0]
        out[0] = float(find_root(slope, [grid[k]], [grid[k + 1]])[0])
        after = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0) & (np.arange(d.size - 1) > k))
        if after.size:
            j = after[0]
            out[2] = float(find_root(slope, [grid[j]], [grid[j + 1]])[0])
    for k in (0, 2):
        if np.isfinite(out[k]):
            out[k + 1] = float(np.ravel(value(out[k]))[0])
    return out

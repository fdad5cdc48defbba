"""Work along pieces of paths in the (stretch, displacement) plane: a piece holds its charge (FLAT) or
follows one limit curve (a row of ``limits.CHARGE_LIMITS``), and a path along the lowest of a set of
curves is a sequence of such pieces between corners.

Every piece's work is exact where the loading mode has a closed form (differences of a potential at
its ends, :func:`field_potential`), else Gauss-Legendre quadrature of the smooth piece; the electrical
work is the change of the Maxwell energy minus the charge's part of the mechanical work (F is a state
function), so every piece closes its balance exactly.
"""

from __future__ import annotations

import numpy as np

from . import limits
from .arrays import first_true, running_sum
from .membrane import Membrane
from .roots import find_root

#: the path mode of a piece that holds its charge
FLAT = -1
#: scan points that bracket the corners of a path along the lowest curve
EDGE_SCAN_POINTS = 64
#: points of the finer scan of a scan interval where the lowest curve changes
SUB_POINTS = 17

#: Gauss-Legendre nodes and weights on [0, 1] for pieces with no closed form (a smooth piece: its corners
#: are found first); 2 panels of 16 integrate the work to ~1e-15 relative (tests)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)
_QUAD_PANELS = 2
_EDGES = np.linspace(0.0, 1.0, _QUAD_PANELS + 1)
#: the composite rule's nodes and weights on [0, 1]
_QUAD_T = np.concatenate([lo + (hi - lo) * 0.5 * (_GL_X + 1.0) for lo, hi in zip(_EDGES[:-1], _EDGES[1:])])
_QUAD_W = np.concatenate([(hi - lo) * 0.5 * _GL_W for lo, hi in zip(_EDGES[:-1], _EDGES[1:])])


def curve_sq_of_mode(membrane: Membrane, bounds: object, mode, level_sq, lam):
    """D^2 [C^2/m^4] on each piece at stretch lam: the held level (FLAT) or the curve the piece follows."""
    out = np.broadcast_to(np.asarray(level_sq, float), np.shape(lam)).copy()
    for k, c in enumerate(limits.CHARGE_LIMITS):
        m = mode == k
        if m.all():  # every piece on this curve (the usual case): no masks
            return np.broadcast_to(c.curve(membrane, lam, bounds), np.shape(lam)).copy()
        if np.any(m):
            out[m] = np.broadcast_to(c.curve(membrane, lam, bounds), np.shape(lam))[m]
    return out


def field_potential(membrane: Membrane, bounds: object, mode, level_sq, lam, energy=None):
    """Per-volume potential Q [J/m^3] of the charge's part of the mechanical work along each piece: the work
    along a piece from l0 to l1 is dW + dQ, with -dQ the integral of D^2 a' / (eps a^3) on the piece's curve
    (the work conjugate is W' - D^2 a' / (eps a^3)); nan where the mode has no closed form:
      flat (D^2 = c):       c / (2 eps a^2)
      tension (s1 = s_m):   the loading mode's work along it, minus W (2 s_m lam - W equal-biaxially)
      breakdown:            -2 eps/S^2 G(sqrt(a)),  G an antiderivative of E_B(u)^2 / u
      output voltage:       -k^2 a^2 / (2 eps),  k = eps phi_out / L3
      instability (EMI):    -(lam W' - W) / (2p - 1)  for a = c lam^p (-(2 lam s_mech - W) / 3 equal-biaxially)
    since along the breakdown curve D^2 a' / (eps a^3) = eps E_B^2 a' / (S^2 a) = 2 eps/S^2 E_B(u)^2 / u du/dlam.
    energy: W at lam, when the caller has it."""
    L, mat = membrane.loading, membrane.material

    def W():
        return membrane.strain_energy(lam) if energy is None else energy

    eps = membrane.permittivity_F_per_m
    out = np.full(np.shape(lam), np.nan)
    a = None
    m = mode == FLAT
    if m.any():
        a = membrane.areal_stretch(lam)
        out[m] = (level_sq / (2.0 * eps * a * a))[m]
    m = mode == limits.ROW[limits.TENSION]
    if m.any():
        t = L.tension_work(mat, lam, bounds.min_stress_Pa)
        if t is not None:
            out[m] = (t - W())[m]
    m = mode == limits.ROW[limits.BREAKDOWN]
    if m.any():
        g = membrane.breakdown.square_over_stretch_antiderivative(L.breakdown_stretch(lam))
        out[m] = np.broadcast_to(-2.0 * eps / bounds.breakdown_safety**2 * g, np.shape(lam))[m]
    m = mode == limits.ROW[limits.OUTPUT_VOLTAGE]
    if m.any():
        a = membrane.areal_stretch(lam) if a is None else a
        k = eps * bounds.output_voltage_V / membrane.L3_m
        out[m] = np.broadcast_to(-k**2 * a * a / (2.0 * eps), np.shape(lam))[m]
    m = mode == limits.ROW[limits.INSTABILITY]
    p = L.areal_exponent()
    if m.any() and p is not None and not membrane.port.pressure_driven:  # a pressure's boundary: quadrature
        out[m] = (-(lam * L.work_stress(mat, lam) - W()) / (2.0 * p - 1.0))[m]
    return out


def _quadrature_field_work(membrane: Membrane, bounds: object, mode, level_sq, l_from, l_to):
    """-integral of D^2 a' / (eps a^3) from l_from to l_to on each piece's curve [J/m^3], by Gauss-Legendre
    quadrature (the charge's part of the mechanical work, where no closed form is known)."""
    span = l_to - l_from
    lam = l_from + span * _QUAD_T[:, None]
    d2 = np.maximum(curve_sq_of_mode(membrane, bounds, np.broadcast_to(mode, lam.shape), level_sq, lam), 0.0)
    a, da, _ = membrane.loading.areal(lam)
    return -span * np.tensordot(_QUAD_W, d2 * da / (membrane.permittivity_F_per_m * a * a * a), axes=1)


def piece_work(membrane: Membrane, bounds: object, mode, level_sq, l_from, l_to):
    """(mechanical, electrical) work per volume [J/m^3] done ON the film along pieces of a path from l_from
    to l_to (arrays (n,) over the designs of the membrane): each follows its mode's curve, or holds D^2 =
    level_sq (FLAT). Mechanical dW + dQ (:func:`_field_potential`); electrical the change of the Maxwell
    energy D^2 / (2 eps a^2) minus dQ (F is a state function)."""
    mode = np.asarray(mode)
    l_from, l_to = np.broadcast_arrays(np.asarray(l_from, float), np.asarray(l_to, float))
    level_sq = np.broadcast_to(np.asarray(level_sq, float), l_from.shape)
    if membrane.loading.free:
        return _free_piece_work(membrane, bounds, mode, level_sq, l_from, l_to)
    w_to, w_from = membrane.strain_energy(l_to), membrane.strain_energy(l_from)
    dq = (field_potential(membrane, bounds, mode, level_sq, l_to, w_to)
          - field_potential(membrane, bounds, mode, level_sq, l_from, w_from))
    open_form = np.isnan(dq) & (mode != FLAT)
    if open_form.any():
        j = np.flatnonzero(open_form)
        whole = j.size == l_from.size
        sub = membrane if whole else membrane.take(j)
        b = bounds if whole else bounds.take(j)
        dq[j] = _quadrature_field_work(sub, b, mode[j], level_sq[j], l_from[j], l_to[j])
    mech = w_to - w_from + dq
    eps = membrane.permittivity_F_per_m
    a_to, a_from = membrane.areal_stretch(l_to), membrane.areal_stretch(l_from)
    d_to = np.maximum(curve_sq_of_mode(membrane, bounds, mode, level_sq, l_to), 0.0)
    d_from = np.maximum(curve_sq_of_mode(membrane, bounds, mode, level_sq, l_from), 0.0)
    elec = np.where(mode == FLAT, 0.0, d_to / (2.0 * eps * a_to * a_to) - d_from / (2.0 * eps * a_from * a_from) - dq)
    return mech, elec


def _free_piece_work(membrane: Membrane, bounds: object, mode, level_sq, l_from, l_to):
    """:func:`piece_work` where lambda2 is free (s2 = 0: no work along 2): a held charge's mechanical work is
    the change of F at that charge; along a curve it is s1 integrated by Gauss-Legendre quadrature (on the
    curve's charge), except along the loss of tension, where s1 = s_min (the mode's ``tension_work``: a piece
    is on its curve throughout, the corners where it leaves it are the pieces' ends); the electrical work is
    the change of F less it."""
    D_to = np.sqrt(np.maximum(curve_sq_of_mode(membrane, bounds, mode, level_sq, l_to), 0.0))
    D_from = np.sqrt(np.maximum(curve_sq_of_mode(membrane, bounds, mode, level_sq, l_from), 0.0))
    dF = membrane.free_energy_density(l_to, D_to) - membrane.free_energy_density(l_from, D_from)
    mech = dF.copy()
    L, s_min = membrane.loading, bounds.min_stress_Pa
    tension = mode == limits.ROW[limits.TENSION]
    t_to = L.tension_work(membrane.material, l_to, s_min) if tension.any() else None
    if t_to is not None:
        mech = np.where(tension, t_to - L.tension_work(membrane.material, l_from, s_min), mech)
    else:
        tension = np.zeros(np.shape(mode), bool)
    on = np.flatnonzero((mode != FLAT) & ~tension)
    if on.size:
        whole = on.size == l_from.size
        sub = membrane if whole else membrane.take(on)
        b = bounds if whole else bounds.take(on)
        span = (l_to - l_from)[on]
        lam = l_from[on] + span * _QUAD_T[:, None]
        d2 = curve_sq_of_mode(sub, b, np.broadcast_to(mode[on], lam.shape), level_sq[on], lam)
        s1 = sub.nominal_stress(lam, np.sqrt(np.maximum(d2, 0.0)))
        mech[on] = span * np.tensordot(_QUAD_W, s1, axes=1)
    return mech, dF - mech


def crossing_partner(membrane: Membrane, sel, a, lo, hi):
    """The curve that row a of ``limits.CHARGE_LIMITS`` is known to meet in [lo, hi] (``Loading.crossings``), per
    design sel of the batch, and where: (row, stretch) arrays of sel's shape (-1 and nan where none is known)."""
    partner = np.full(np.shape(sel), -1)
    at_out = np.full(np.shape(sel), np.nan)
    for pair, at in membrane.loading.crossings().items():
        rows_ab = [k for k, c in enumerate(limits.CHARGE_LIMITS) if c.name in pair]
        if len(rows_ab) != 2:
            continue
        at = np.broadcast_to(np.asarray(at, float), (membrane.batch_size,))[sel] if np.ndim(at) else \
            np.full(np.shape(sel), float(at))
        for row, other in (rows_ab, rows_ab[::-1]):
            hit = (a == row) & (lo <= at) & (at <= hi)
            partner[hit], at_out[hit] = other, at[hit]
    return partner, at_out


def known_crossing(membrane: Membrane, sel, a, b, lo, hi):
    """Where rows a and b of ``limits.CHARGE_LIMITS`` are known to cross in [lo, hi], per design sel:
    (stretch, known) arrays of sel's shape (stretch nan where not known)."""
    partner, at = crossing_partner(membrane, sel, a, lo, hi)
    known = (partner >= 0) & (partner == b) & (a != b)
    return np.where(known, at, np.nan), known


def lowest_curve_work(membrane: Membrane, spec, curves, lam_top, lam_bottom, scan_points: int = EDGE_SCAN_POINTS,
                      xtol: float = 1e-13, scan=None):
    """Work done ON the film per reference volume [J/m^3] along D^2 = max(0, lowest of ``curves``) from
    lam_top down to lam_bottom: (mechanical, electrical), arrays (n,). ``curves(membrane, spec, lam)`` gives
    the rows of ``limits.CHARGE_LIMITS`` it follows (their order: row k is the path mode k; ``only=`` a set of
rows to evaluate, the others inf); membrane and
    spec (anything with ``take`` and ``bounds``) are batches of n designs. The corners where the lowest
    curve changes are found by a scan, a finer scan of each interval where it does, and a bracketing root
    finder. scan: (nodes (G, n) descending to lam_bottom, their curves) of a scan already made over a range
    that holds [lam_bottom, lam_top]: its nodes above lam_top are moved onto it, not evaluated again."""
    lam_top = np.asarray(lam_top, float)
    lam_bottom = np.asarray(lam_bottom, float)
    n = lam_top.size
    if scan is None:
        frac = np.linspace(0.0, 1.0, scan_points)[:, None]
        nodes = lam_top - (lam_top - lam_bottom) * frac  # (G, n), descending
        raw = curves(membrane, spec, nodes)
    else:
        nodes, raw = scan
        above = nodes >= lam_top
        nodes = np.where(above, lam_top, nodes)
        raw = np.where(above[None], curves(membrane, spec, lam_top[None])[:, :1], raw)
    ZERO = raw.shape[0]  # the path mode of a piece with no charge allowed (row of the zero curve)

    def _modes(raw):
        """The piece each point lies on: the lowest curve, or ZERO where it is not positive."""
        low = raw.min(axis=0)
        return np.where(low > 0.0, np.argmin(raw, axis=0), ZERO)

    def _values(m, s, x, only=None):
        """The curves at x with the zero curve appended (rows indexed by mode); only: the rows needed."""
        r = curves(m, s, x, only=only)
        return np.concatenate([r, np.zeros((1,) + r.shape[1:])], axis=0)

    def _work(m, s, mode, lam_from, lam_to):
        legs_mode = np.where(mode == ZERO, FLAT, mode)  # the rows are the curve modes
        return piece_work(m, s.bounds, legs_mode, np.zeros_like(lam_to), lam_from, lam_to)

    node_mode = _modes(raw)
    mode = node_mode[0].copy()
    seg_start = lam_top.copy()
    mech = np.zeros(n)
    elec = np.zeros(n)

    def close(sel, t, new_mode):
        m, s = membrane.take(sel), spec.take(sel)
        # a piece between two corners found at one place (to the corners' tolerance) has no extent to follow its
        # curve over: taken without charge (its curve may not even be defined across it, a free width's first root
        # jumping from near the uncharged width to none where W_22 changes sign there)
        tiny = np.abs(t - seg_start[sel]) <= 4.0 * (xtol + 2.0 * np.finfo(float).eps * np.abs(t))
        w_mech, w_elec = _work(m, s, np.where(tiny, ZERO, mode[sel]), seg_start[sel], t)
        mech[sel] += w_mech
        elec[sel] += w_elec
        seg_start[sel] = t
        mode[sel] = new_mode

    def corner(sel, a, b, lo, hi):
        """Where the piece a gives way to b, in [lo, hi] (v_a - v_b changes sign there)."""
        cols = np.arange(sel.size)

        rows = set(np.concatenate([a, b]).tolist()) - {ZERO}  # the two pieces' curves alone

        def g(x, j):
            v = _values(membrane.take(sel[j]), spec.take(sel[j]), x, rows)
            return v[a[j], np.arange(j.size)] - v[b[j], np.arange(j.size)]

        ga, gb = g(lo, cols), g(hi, cols)
        t = np.array(hi, dtype=float)
        bracket = ga * gb <= 0.0
        # where the mode knows the two curves' crossing in the bracket, the corner is there
        at, known = known_crossing(membrane, sel, a, b, lo, hi)
        known &= bracket
        t[known] = at[known]
        search = np.flatnonzero(bracket & ~known)
        if search.size == sel.size:
            t = find_root(g, lo, hi, fa=ga, fb=gb, xtol=xtol)
        elif search.size:
            sub = sel[search]
            a_s, b_s = a[search], b[search]

            def g_sub(x, j):
                v = _values(membrane.take(sub[j]), spec.take(sub[j]), x, rows)
                return v[a_s[j], np.arange(j.size)] - v[b_s[j], np.arange(j.size)]

            t[search] = find_root(g_sub, lo[search], hi[search], fa=ga[search], fb=gb[search], xtol=xtol)
        # a bracket without a sign change (two corners closer than the scan): take its top end
        return np.where(bracket, t, hi)

    def corners(ch, i, j, lo, hi, low_at_lo, low_at_hi):
        """Close the pieces of designs ch between a change of mode i (at hi) to j (at lo); into or out of
        the zero piece through another curve makes two corners."""
        via = np.full(ch.size, -1)
        to_zero = (j == ZERO) & (i != ZERO) & (low_at_lo != i)
        via[to_zero] = low_at_lo[to_zero]
        from_zero = (i == ZERO) & (j != ZERO) & (low_at_hi != j)
        via[from_zero] = low_at_hi[from_zero]
        two = via >= 0
        first_to = np.where(two, via, j)
        t1 = corner(ch, i, first_to, lo, hi)
        close(ch, t1, first_to)
        if two.any():
            sel = ch[two]
            t2 = corner(sel, first_to[two], j[two], lo[two], t1[two])
            close(sel, t2, j[two])

    # the scan intervals where the piece changes, taken in turn by every design at once: the i-th change of
    # each design that has one (a loop over changes, not over the scan)
    changes = node_mode[1:] != node_mode[:-1]  # (G - 1, n): the interval ending at node k + 1 changes
    count = changes.sum(axis=0)
    order = running_sum(changes)
    for i in range(int(count.max(initial=0))):
        ch = np.flatnonzero(count > i)
        k = first_true(order[:, ch] == i + 1) + 1  # the interval (node k - 1, node k)
        # scan it finer, so that a curve that binds over less than one interval (three pieces in one
        # interval) is not stepped over
        top, bottom = np.minimum(seg_start[ch], nodes[k - 1, ch]), nodes[k, ch]
        sub = top - (top - bottom) * np.linspace(0.0, 1.0, SUB_POINTS)[:, None]  # (SUB_POINTS, len(ch))
        sub_raw = curves(membrane.take(ch), spec.take(ch), sub)
        sub_raw[:, 0], sub_raw[:, -1] = raw[:, k - 1, ch], raw[:, k, ch]
        sub_mode = _modes(sub_raw)
        sub_mode[-1] = node_mode[k, ch]
        # the finer scan's changes in turn, each design's next one at once (not a pass per sub-point: a
        # design's corners depend on its own path alone)
        look_from = np.ones(ch.size, dtype=int)
        rows = np.arange(SUB_POINTS)[:, None]
        while True:
            change = (sub_mode != mode[ch][None, :]) & (rows >= look_from[None, :])
            w = np.flatnonzero(change.any(axis=0))
            if w.size == 0:
                break
            q = first_true(change[:, w])
            sel = ch[w]
            hi = np.minimum(seg_start[sel], sub[q - 1, w])
            corners(sel, mode[sel], sub_mode[q, w], sub[q, w], hi,
                    np.argmin(sub_raw[:, q, w], axis=0), np.argmin(sub_raw[:, q - 1, w], axis=0))
            look_from[w] = q + 1
    close(np.arange(n), lam_bottom * np.ones(n), mode)
    if membrane.loading.free:
        # F at the path's two ends, not piece by piece: where a curve ends at a fold (a voltage curve at the
        # runaway) its corner is found to xtol in stretch but its charge only to about sqrt(xtol)
        ends = [np.sqrt(np.maximum(curves(membrane, spec, x[None]).min(axis=0)[0], 0.0)) for x in (lam_top, lam_bottom)]
        elec = (membrane.free_energy_density(lam_bottom, ends[1]) - membrane.free_energy_density(lam_top, ends[0])
                - mech)
    return mech, elec

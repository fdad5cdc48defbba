"""Limits of the allowable states, as curves in the (stretch, displacement) plane: the one table.

Each charge limit is given as the *square* of the nominal displacement, ``D_X(lam)**2``
[C^2/m^4], with its derivative in the driven stretch: squares are smooth where the
boundaries themselves have square-root points (``D_T`` at the slack stretch). With the areal
stretch ``a = lambda1 lambda2`` of the loading mode (``core.kinematics``):

- loss of tension            s1 >= s_min      D_T^2  = eps a^2 lambda1 (W_1 - s_min)   (may be < 0)
- transverse tension         s2 >= s_min      D_T2^2 = eps a^2 lambda2 (W_2 - s_min)   (a clamped lambda2)
- breakdown                  E <= E_B / S     D_B^2  = (eps a E_B(sqrt(a)) / S)^2
- output voltage             phi <= phi_out   D_V^2  = (eps a^2 phi_out / L3)^2
- instability (EMI)          D^2 < eps W'' a^4 / (a'^2 + a a'')                       (force control)
- rupture                    max(lambda1, lambda2) <= lam_rupture

Equal-biaxially (a = lam^2): D_T^2 = eps lam^5 (s_mech - s_min), D_B = eps lam^2 E_B / S,
D_V = eps lam^4 phi_out / L3, D_EMI^2 = eps lam^6 s_mech' / 3 (MODEL.md section 3).

:data:`CHARGE_LIMITS` is the table: the rows of :func:`curves_sq` in order, with which loading modes
and which mechanical control each applies to. An open circuit's events are its first
``OPEN_CIRCUIT_EVENTS`` rows; the upper edge of the allowable region (the envelope) is all of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .membrane import Membrane

TENSION = "tension"
TRANSVERSE_TENSION = "transverse_tension"
BREAKDOWN = "breakdown"
OUTPUT_VOLTAGE = "output_voltage"
INSTABILITY = "instability"
RUPTURE = "rupture"
FIT_RANGE = "breakdown_fit_range"

#: Relative tolerance under which a state on a boundary counts as on it, not past it.
BOUNDARY_RTOL = 1e-9


@dataclass(frozen=True)
class _Bounds:
    """The bounds one curve reads, where a caller gives them one by one."""

    min_stress_Pa: object = 0.0
    breakdown_safety: object = 1.0
    output_voltage_V: object = np.nan
    force_control: object = None


@dataclass(frozen=True)
class ChargeLimit:
    """A row of the table: a limit on the charge, its curve D^2(lam) and derivative (functions of the
    membrane, the stretches and the cycle's bounds), and when it counts: ``clamped_only`` (only where the
    rig holds lambda2), ``force_only`` (only under force control)."""

    name: str
    curve_sq: object
    derivative: object
    clamped_only: bool = False
    force_only: bool = False

    def applies(self, membrane: Membrane) -> bool:
        return membrane.loading.clamped or not self.clamped_only

    def curve(self, membrane: Membrane, lam, bounds, cache=None, widths=None):
        """The row's D^2 [C^2/m^4] at stretches lam (its curve on s2 = 0 where lambda2 is free; there
        ``widths``, a dict, gets its lambda2 under the row's name)."""
        if membrane.loading.free:
            d2, l2 = _free_curve(membrane, self.name, lam, bounds, getattr(bounds, "force_control", None))[:2]
            if widths is not None:
                widths[self.name] = l2
            return d2
        return self.curve_sq(membrane, lam, bounds, cache)

    def slope(self, membrane: Membrane, lam, bounds, cache=None, known=None):
        """d/dlam of :meth:`curve` [C^2/m^4] (known: the curve's (D^2, lambda2) at lam, from :meth:`curve`: where
        lambda2 is free it spares the root search; a tension's slope reads its D^2, lambda2 may be None)."""
        if membrane.loading.free:
            return _free_curve_sq_derivative(membrane, self.name, lam, bounds, getattr(bounds, "force_control", None),
                                             known=known)
        return self.derivative(membrane, lam, bounds, cache, None if known is None else known[0])


def _areal(membrane: Membrane, lam):
    return membrane.loading.areal(lam)


def tension_boundary_sq(membrane: Membrane, lam, min_stress_Pa=0.0, w1=None):
    """D_T(lam)^2 = eps a^2 lambda1 (W_1 - s_min) [C^2/m^4]: s1 = s_min (w1: W_1 when already known)."""
    if membrane.loading.free:
        return _free_curve_sq(membrane, TENSION, lam, _Bounds(min_stress_Pa=min_stress_Pa))
    lam = np.asarray(lam, dtype=float)
    a = membrane.areal_stretch(lam)
    w1 = membrane.loading.stress(membrane.material, lam) if w1 is None else w1
    return membrane.permittivity_F_per_m * a * a * lam * (w1 - min_stress_Pa)


def tension_boundary_sq_derivative(membrane: Membrane, lam, min_stress_Pa=0.0, w=None, d2=None):
    """d(D_T^2)/dlam [C^2/m^4] (w: ``Loading.stresses_and_derivatives`` when already known; d2: D_T^2 at lam, when
    known: then d(D_T^2)/dlam = D_T^2 (2 a'/a + 1/lam) + eps a^2 lam W_1')."""
    if membrane.loading.free:
        return _free_curve_sq_derivative(membrane, TENSION, lam, _Bounds(min_stress_Pa=min_stress_Pa))
    lam = np.asarray(lam, dtype=float)
    a, da, _ = _areal(membrane, lam)
    L, m = membrane.loading, membrane.material
    if d2 is not None:
        dw1 = L.stress_derivative(m, lam) if w is None else w[2]
        return d2 * (2.0 * da / a + 1.0 / lam) + membrane.permittivity_F_per_m * a * a * lam * dw1
    w1, dw1 = (L.stress(m, lam), L.stress_derivative(m, lam)) if w is None else (w[0], w[2])
    return membrane.permittivity_F_per_m * ((2.0 * a * da * lam + a * a) * (w1 - min_stress_Pa) + a * a * lam * dw1)


def transverse_tension_boundary_sq(membrane: Membrane, lam, min_stress_Pa=0.0, w2=None):
    """D_T2(lam)^2 = eps a^2 lambda2 (W_2 - s_min) [C^2/m^4]: s2 = s_min (inf where lambda2 is not held;
    w2: W_2 when already known)."""
    lam = np.asarray(lam, dtype=float)
    L = membrane.loading
    if not L.clamped:  # (s2 = 0 by construction where lambda2 is free)
        return np.full(np.broadcast_shapes(lam.shape, np.shape(min_stress_Pa)), np.inf)
    a = membrane.areal_stretch(lam)
    l2 = L.transverse(lam)[0]
    w2 = L.transverse_stress(membrane.material, lam) if w2 is None else w2
    return membrane.permittivity_F_per_m * a * a * l2 * (w2 - min_stress_Pa)


def transverse_tension_boundary_sq_derivative(membrane: Membrane, lam, min_stress_Pa=0.0, w=None, d2=None):
    """d(D_T2^2)/dlam [C^2/m^4] (0 where lambda2 is not held; w: ``Loading.stresses_and_derivatives``; d2: D_T2^2
    at lam, when known: then D_T2^2 (2 a'/a + l2'/l2) + eps a^2 l2 W_2')."""
    lam = np.asarray(lam, dtype=float)
    L, m = membrane.loading, membrane.material
    if not L.clamped:
        return np.zeros(np.broadcast_shapes(lam.shape, np.shape(min_stress_Pa)))
    a, da, _ = _areal(membrane, lam)
    l2, dl2, _ = L.transverse(lam)
    if d2 is not None:
        dw2 = L.transverse_stress_derivative(m, lam) if w is None else w[3]
        return d2 * (2.0 * da / a + dl2 / l2) + membrane.permittivity_F_per_m * a * a * l2 * dw2
    w2, dw2 = (L.transverse_stress(m, lam), L.transverse_stress_derivative(m, lam)) if w is None else (w[1], w[3])
    return membrane.permittivity_F_per_m * ((2.0 * a * da * l2 + a * a * dl2) * (w2 - min_stress_Pa)
                                            + a * a * l2 * dw2)


def breakdown_boundary_sq(membrane: Membrane, lam, safety=1.0):
    """D_B(lam)^2 / S^2 = (eps a E_B(sqrt(a)) / S)^2 [C^2/m^4]."""
    if membrane.loading.free:
        return _free_curve_sq(membrane, BREAKDOWN, lam, _Bounds(breakdown_safety=safety))
    lam = np.asarray(lam, dtype=float)
    return (membrane.permittivity_F_per_m * membrane.areal_stretch(lam) * membrane.breakdown_field(lam) / safety) ** 2


def breakdown_boundary_sq_derivative(membrane: Membrane, lam, safety=1.0):
    """d(D_B^2 / S^2)/dlam [C^2/m^4]."""
    if membrane.loading.free:
        return _free_curve_sq_derivative(membrane, BREAKDOWN, lam, _Bounds(breakdown_safety=safety))
    lam = np.asarray(lam, dtype=float)
    a, da, _ = _areal(membrane, lam)
    eb = membrane.breakdown_field(lam)
    deb = membrane.breakdown_field_derivative(lam)
    k = (membrane.permittivity_F_per_m / safety) ** 2
    return 2.0 * k * a * eb * (da * eb + a * deb)


def output_voltage_boundary_sq(membrane: Membrane, lam, output_voltage_V):
    """D_V(lam)^2 = (eps a^2 phi_out / L3)^2 [C^2/m^4]; inf where phi_out is nan (unset)."""
    if membrane.loading.free:
        return _free_curve_sq(membrane, OUTPUT_VOLTAGE, lam, _Bounds(output_voltage_V=np.asarray(output_voltage_V, float)))
    lam = np.asarray(lam, dtype=float)
    d = membrane.displacement_at_voltage(lam, output_voltage_V)
    return np.where(np.isnan(d), np.inf, d**2)


def output_voltage_boundary_sq_derivative(membrane: Membrane, lam, output_voltage_V):
    """d(D_V^2)/dlam [C^2/m^4] (0 where phi_out is unset)."""
    if membrane.loading.free:
        return _free_curve_sq_derivative(membrane, OUTPUT_VOLTAGE, lam,
                                         _Bounds(output_voltage_V=np.asarray(output_voltage_V, float)))
    lam = np.asarray(lam, dtype=float)
    a, da, _ = _areal(membrane, lam)
    k = membrane.permittivity_F_per_m * output_voltage_V / membrane.L3_m
    return np.where(np.isnan(k), 0.0, 4.0 * k**2 * a**3 * da)


def emi_boundary_sq(membrane: Membrane, lam, force=None):
    """D_EMI(lam)^2 = eps W'' a^4 / (a'^2 + a a'') [C^2/m^4]: stable under force control and voltage control
    below it (the Hessian of F - phi D / L3 over lambda1 and D; equal-biaxially eps lam^6 s_mech' / 3); where
    lambda2 is free, over lambda2 and D too, under either control (force: per design, under force control).
    Driven by a pressure (``core.ports``), eps a^4 (W'' - kappa W') / (a'^2 + a a'' - kappa a a'): the Hessian of
    V0 F - p V - phi Q, which is negative with no charge past the pressure's limit point (snap-through)."""
    if membrane.loading.free:
        return _free_curve_sq(membrane, INSTABILITY, lam, None, force)
    if membrane.loading.free_in_stability:
        return _traced_emi_sq(membrane, lam, force)
    lam = np.asarray(lam, dtype=float)
    a, da, dda = _areal(membrane, lam)
    L, mat = membrane.loading, membrane.material
    if not membrane.port.pressure_driven:
        return membrane.permittivity_F_per_m * L.work_stiffness(mat, lam) * a**4 / (da * da + a * dda)
    # a pressure does work on the volume's curvature too: kappa = V'' / V' (core.ports)
    k = membrane.port.volume_curvature(lam)
    w1 = L.work_stress(mat, lam)
    with np.errstate(invalid="ignore"):
        d2 = (membrane.permittivity_F_per_m * (L.work_stiffness(mat, lam) - k * w1) * a**4
              / (da * da + a * dda - k * a * da))
    # a flat diaphragm (kappa -> -inf): the limit eps a^3 W' / a', which is the tension boundary with s_min = 0
    flat = membrane.permittivity_F_per_m * a**3 * w1 / da
    return np.where(np.isfinite(k), d2, flat)


def _traced_emi_sq(membrane: Membrane, lam, force=None):
    """D_EMI^2 of a free width traced along a leg (its lambda2 known at lam) [C^2/m^4] (:func:`_emi_sq_at`)."""
    l1 = np.asarray(lam, dtype=float)
    return _emi_sq_at(membrane.material, membrane.permittivity_F_per_m, l1, membrane.loading.transverse_stretch(l1),
                      force)


def _emi_sq_at(material, permittivity_F_per_m, l1, l2, force=None):
    """D_EMI^2 of a free width at (l1, l2), the springs alone at that width [C^2/m^4]: the Hessian of F - phi D / L3
    over (lambda2, D), lambda1 too under force control, positive below X = D^2 / (eps l1^2 l2^2) = l2^2 W_22 and,
    under force control, below the least positive root of (W_11 - X/l1^2)(W_22 - X/l2^2) - (W_12 - 2X/(l1 l2))^2;
    negative where no charge is stable there (W_22 <= 0: nothing holds the width)."""
    _, _, _, w11, w12, w22 = material.planar(l1, l2, 2, False)
    X = l2 * l2 * w22
    if force is not None and np.any(force):
        # -3 X^2 / (l1 l2)^2 + X (4 W_12 / (l1 l2) - W_11 / l2^2 - W_22 / l1^2) + W_11 W_22 - W_12^2 = 0
        a = -3.0 / (l1 * l2) ** 2
        b = 4.0 * w12 / (l1 * l2) - w11 / l2**2 - w22 / l1**2
        c = w11 * w22 - w12 * w12
        with np.errstate(invalid="ignore"):
            root = (-b - np.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)  # a < 0: the positive root where c > 0
        # (c <= 0: unstable with no charge under force control, its force falling with the stretch: below 0, in Pa
        # as X is, through 0 where c is)
        with np.errstate(divide="ignore", invalid="ignore"):
            below = c / (np.abs(w11) + np.abs(w22))
        both = np.where(c > 0, np.minimum(X, root), np.minimum(X, np.where(np.isfinite(below), below, 0.0)))
        X = np.where(np.broadcast_to(np.asarray(force, bool), np.shape(X)), both, X)
    return permittivity_F_per_m * (l1 * l2) ** 2 * X


def uncharged_emi_sq(membrane: Membrane, lam, force=None):
    """The sign that matters of D_EMI^2 for states with no charge [C^2/m^4]: where lambda2 is free, the springs'
    Hessian at the uncharged width (negative: the uncharged strip is unstable, its width held by nothing; no
    root search, as :func:`emi_boundary_sq` would make); otherwise :func:`emi_boundary_sq` itself."""
    if membrane.loading.free:
        lam = np.asarray(lam, dtype=float)
        return _emi_sq_at(membrane.material, membrane.permittivity_F_per_m, lam,
                          membrane.loading.uncharged_transverse(lam), force)
    return emi_boundary_sq(membrane, lam, force)


def emi_boundary_sq_derivative(membrane: Membrane, lam, step=1e-6, force=None):
    """d(D_EMI^2)/dlam [C^2/m^4], by a central difference (the edge only asks where it turns)."""
    lam = np.asarray(lam, dtype=float)
    h = step * lam
    return (emi_boundary_sq(membrane, lam + h, force) - emi_boundary_sq(membrane, lam - h, force)) / (2.0 * h)


def breakdown_stress(membrane: Membrane, lam, safety=1.0):
    """The breakdown boundary in the stress-stretch plane, s1 on D_B [Pa] (equal-biaxially the seed's
    eq. 20, s_mech - eps (E_B/S)^2 / lam)."""
    lam = np.asarray(lam, dtype=float)
    return membrane.nominal_stress(lam, np.sqrt(breakdown_boundary_sq(membrane, lam, safety)))


# --- a free lambda2 (uniaxial): each curve is the first root in lambda2 of a residual on s2 = 0 ------------
# On s2 = 0, D^2 = eps l1^2 l2^3 W_2 and X = D^2 / (eps l1^2 l2^2) = l2 W_2, so every limit is a condition on
# (l1, l2) alone, positive within it:
#   tension      W_1 - l2 W_2 / l1 - s_min                       (s1 = W_1 - X / l1)
#   breakdown    (E_B(sqrt(l1 l2)) / S)^2 - l2 W_2 / eps          (E^2 = X / eps)
#   output       phi_out^2 eps l1^2 l2 / L3^2 - W_2               (phi^2 = L3^2 W_2 / (eps l1^2 l2))
#   instability  the Hessian of F - phi D / L3 over (l2, D), with lambda1 too under force control, reduced
#                over D (the voltage-held case, as equal-biaxially): W_22 - X / l2^2 > 0, and
#                (W_11 - X / l1^2)(W_22 - X / l2^2) - (W_12 - 2 X / (l1 l2))^2 > 0 under force control


def _output_k(m: Membrane, bounds):
    """phi_out^2 eps / L3^2 [Pa] (0 where there is no output voltage)."""
    c = bounds.output_voltage_V**2 * m.permittivity_F_per_m / m.L3_m**2
    return np.where(np.isnan(c), 0.0, c)


def _free_residual(m: Membrane, name, bounds, force):
    """(the residual ``r(l1, l2, w)`` of a limit where lambda2 is free, positive within it, and the material
    order it reads)."""
    eps = m.permittivity_F_per_m
    if name == TENSION:
        s_min = bounds.min_stress_Pa
        return (lambda l1, l2, w: w[1] - l2 * w[2] / l1 - s_min), 1
    if name == BREAKDOWN:
        S = bounds.breakdown_safety
        return (lambda l1, l2, w: (m.breakdown.field(np.sqrt(l1 * l2)) / S) ** 2 - l2 * w[2] / eps), 1
    if name == OUTPUT_VOLTAGE:
        c = _output_k(m, bounds)
        return (lambda l1, l2, w: c * l1 * l1 * l2 - w[2]), 1

    def emi(l1, l2, w):
        X = l2 * w[2]
        h22 = w[5] - X / (l2 * l2)
        if force is None or not np.any(force):
            return h22
        det = (w[3] - X / (l1 * l1)) * h22 - (w[4] - 2.0 * X / (l1 * l2)) ** 2
        return np.where(force, np.where(h22 > 0, det, -1.0), h22)

    return emi, 2


def _free_residual_partials(m: Membrane, name, bounds):
    """(r_1, r_2) of :func:`_free_residual`'s residual as ``f(l1, l2, w)`` from W's derivatives to order 2
    (w: ``material.planar(l1, l2, 2)``), for every limit but the instability (whose residual is second order
    already): None there."""
    eps = m.permittivity_F_per_m
    if name == TENSION:  # r = W_1 - l2 W_2 / l1 - s_min
        return lambda l1, l2, w: (w[3] - l2 * w[4] / l1 + l2 * w[2] / (l1 * l1), w[4] - w[2] / l1 - l2 * w[5] / l1)
    if name == BREAKDOWN:  # r = (E_B(s) / S)^2 - l2 W_2 / eps, s = sqrt(l1 l2)
        S2 = bounds.breakdown_safety**2

        def breakdown(l1, l2, w):
            s = np.sqrt(l1 * l2)
            g = m.breakdown.field(s) * m.breakdown.derivative(s) / (S2 * s)  # d(E_B^2 / S^2)/ds / (2 s)
            return g * l2 - l2 * w[4] / eps, g * l1 - (w[2] + l2 * w[5]) / eps

        return breakdown
    if name == OUTPUT_VOLTAGE:  # r = c l1^2 l2 - W_2
        c = _output_k(m, bounds)
        return lambda l1, l2, w: (2.0 * c * l1 * l2 - w[4], c * l1 * l1 - w[5])
    return None


def _curve_root(m: Membrane, name, bounds, force, one=False):
    """(lambda2 on a limit's curve where lambda2 is free, as a function of the driven stretches; its residual
    ``r(l1, l2, w)``; the material order that reads). one: the film is one design, its bounds scalars (the
    residual reads nothing of a batch, so the roots are found at the points still open alone)."""
    L, mat = m.loading, m.material
    residual, order = _free_residual(m, name, bounds, force)
    if name == OUTPUT_VOLTAGE:  # below the runaway, where the voltage rises with the charge
        c = _output_k(m, bounds)
        return (lambda l1: L.voltage_transverse(mat, l1, c * l1 * l1)), residual, order
    return (lambda l1: L.first_root(mat, l1, residual, order=order, pointwise=one)), residual, order


#: the bounds a film's curve reads (:func:`uniform_bounds`)
BOUND_NAMES = ("min_stress_Pa", "breakdown_safety", "output_voltage_V")


def uniform_bounds(bounds) -> "_Bounds | None":
    """The bounds as one design's (:data:`BOUND_NAMES`) where every design has the same (nan the same as nan),
    else None (also where there are no designs); kept on the bounds, and a subset taken of them keeps it
    (``legs.BoundaryLimits.take``)."""
    kept = bounds.__dict__.get("_uniform", False) if hasattr(bounds, "__dict__") else False
    if kept is not False:
        return kept
    values = {}
    for f in BOUND_NAMES:
        v = np.asarray(getattr(bounds, f, getattr(_Bounds, f)), float)
        if v.size == 0 or not np.all((v == v.flat[0]) | (np.isnan(v) & np.isnan(v.flat[0]))):
            values = None
            break
        values[f] = v.flat[0]
    out = None if values is None else _Bounds(**values)
    if hasattr(bounds, "__dict__"):
        bounds.__dict__["_uniform"] = out
    return out


def _one_film(m: Membrane, lam, bounds, force):
    """(the film as one design, its bounds, its force control) when every design of a batch (stretches ``lam``,
    design axis last) has the same film and bounds: a limit's curve is then one function of lambda1. None
    otherwise (also where the batch's arrays would give the curve a shape of more than the stretches')."""
    one = m.one_film()
    if one is None or np.ndim(lam) == 0:
        return None
    given = [] if bounds is None else [np.asarray(getattr(bounds, f, getattr(_Bounds, f)), float) for f in BOUND_NAMES]
    try:
        shape = np.broadcast_shapes(np.shape(lam), m.material.batch_shape, np.shape(m.permittivity_F_per_m),
                                    np.shape(m.L3_m), np.shape(m.breakdown.coefficients_V_per_m)[:-1], np.shape(force),
                                    *(np.shape(v) for v in given))
    except ValueError:  # (the root search says what does not fit)
        return None
    if shape != np.shape(lam):
        return None
    if bounds is not None:
        bounds = uniform_bounds(bounds)
        if bounds is None:
            return None
    if force is not None:
        f = np.asarray(force)
        if f.size == 0 or not np.all(f == f.flat[0]):
            return None
        force = bool(f.flat[0])
    return one, bounds, force


def _curve_key(name, one: Membrane, bounds, force):
    """What a free curve of one film reads: the limit, the film (its material model itself, not its name: a
    model registered again is another; its parameters, permittivity, thickness, breakdown law) and the bounds."""
    b = lambda x: np.asarray(x, float).tobytes()  # noqa: E731
    mat = one.material
    film = (mat.spec, tuple((k, b(v)) for k, v in sorted(mat.params.items())), b(one.permittivity_F_per_m),
            b(one.L3_m), b(one.breakdown.coefficients_V_per_m), b(one.breakdown.stretch_range))
    values = None if bounds is None else (b(bounds.min_stress_Pa), b(bounds.breakdown_safety), b(bounds.output_voltage_V))
    return name, film, values, force


def _free_curve(m: Membrane, name, lam, bounds, force=None):
    """(D^2 [C^2/m^4], lambda2 [-], the residual whose first root lambda2 is, as ``r(l1, l2, w)``, and the
    material order it reads) of a limit where lambda2 is free: at the first lambda2 above the uncharged one where
    the limit's residual falls to 0 (D^2 inf: never; the tension curve continues below 0 as eps a^2 l1 (W_1 -
    s_min) at the uncharged lambda2, where even the uncharged strip is slack)."""
    lam = np.asarray(lam, dtype=float)
    L, mat, eps = m.loading, m.material, m.permittivity_F_per_m
    if name == OUTPUT_VOLTAGE and np.isnan(bounds.output_voltage_V).all():
        inf = np.full(np.broadcast_shapes(lam.shape, np.shape(bounds.output_voltage_V)), np.inf)
        return inf, inf, None, 1
    exact, residual, order = _curve_root(m, name, bounds, force)
    one = _one_film(m, lam, bounds, force)
    l2 = w2 = None
    if one is not None:  # one film: its curve is a function of lambda1 alone, tabulated (once per process)
        material, residual_one, order_one, exact_one, key = _one_film_curve(one, name)
        l2, w2 = L.tabulated_first_root(material, lam, residual_one, order_one, exact_one, key)
    if l2 is None:
        l2 = exact(lam)
    finite = np.isfinite(l2)
    l2f = np.where(finite, l2, 1.0)
    if w2 is None:
        w2 = mat.planar(lam, l2f, 1, False)[2]
    else:  # W_2 from the table's polish; evaluated where the exact search gave the root (one film: at those alone)
        rest = np.flatnonzero(np.isnan(w2) & finite)
        if rest.size:
            w2 = np.array(w2)
            w2.ravel()[rest] = one[0].material.planar(lam.ravel()[rest], l2f.ravel()[rest], 1, False)[2]
    d2 = np.where(finite, eps * lam * lam * (l2f * l2f * l2f) * np.maximum(w2, 0.0), np.inf)
    l20 = L.uncharged_transverse(lam)  # (where a root is pinned, and the width of the uncharged states)
    if name == TENSION:  # the residual at the uncharged width is its slack: not positive there, the root is that width
        d2, l2 = _slack_tension(m, lam, l20, bounds, l2, d2, one)
    if name == INSTABILITY:  # likewise an uncharged strip already unstable: the curve continues below 0
        d2 = _unstable_uncharged(m, lam, l20, force, l2, d2, one)
    if name == OUTPUT_VOLTAGE:
        d2 = np.where(np.isnan(bounds.output_voltage_V), np.inf, d2)
    if np.all(np.isfinite(d2)) and np.shape(l2) == np.shape(d2):  # the states on the curve: lambda2 is known
        D = np.sqrt(np.maximum(d2, 0.0))
        # (where the curve allows no charge the state there is the uncharged one, whatever width the root has: a
        # film whose charged states narrow it, W_2 < 0 above the uncharged width)
        m.remember_transverse(lam, D, np.where(D == 0, l20, l2), handed=True)
    return d2, l2, residual, order


def _one_film_curve(one, name):
    """What a limit's curve of ``one`` film (:func:`_one_film`) is tabulated from, where lambda2 is free: (its
    material, the residual, the material order it reads, the exact roots at 1-D points, the table's key)."""
    exact, residual, order = _curve_root(one[0], name, one[1], one[2], one=True)
    return one[0].material, residual, order, exact, _curve_key(name, *one)


def _pinned(lam, l20, l2):
    """The points of a one-film grid whose root is pinned at the uncharged width l20 (flat indices), with their
    stretches and that width (the only points where a curve can continue below 0)."""
    pinned = np.flatnonzero(l2 == l20)
    return pinned, lam.ravel()[pinned], l20.ravel()[pinned]


def _unstable_uncharged(m: Membrane, lam, l20, force, l2, d2, one=None):
    """The instability's D^2 continued below 0 where even the uncharged strip is unstable (its residual not
    positive at the uncharged width l20, where the root search pins lambda2): :func:`_emi_sq_at` there
    [C^2/m^4]. Only the pinned points are evaluated where the designs are ``one`` film."""
    if one is None:
        below = _emi_sq_at(m.material, m.permittivity_F_per_m, lam, l20, force)
        return np.where((l2 == l20) & (below < 0), below, d2)
    pinned, p, p2 = _pinned(lam, l20, l2)
    if not pinned.size:
        return d2
    below = _emi_sq_at(one[0].material, one[0].permittivity_F_per_m, p, p2, one[2])
    d2 = np.array(d2)
    d2.ravel()[pinned[below < 0]] = below[below < 0]
    return d2


def _slack_tension(m: Membrane, lam, l20, bounds, l2, d2, one=None):
    """The tension curve (D^2, lambda2) continued where the uncharged strip is slack (W_1 - s_min <= 0 at its
    uncharged width l20, where the root search pins lambda2): eps a^2 l1 (W_1 - s_min) there, below 0 [C^2/m^4, -].
    A slack strip's tension residual is not positive at its uncharged width, so only the pinned points can be
    slack: where the designs are ``one`` film (:func:`_one_film`), only they are evaluated."""
    if one is None:
        slack = m.material.planar(lam, l20, 1, False)[1] - bounds.min_stress_Pa
        on = slack <= 0
        return np.where(on, m.permittivity_F_per_m * lam * lam * l20 * l20 * lam * slack, d2), np.where(on, l20, l2)
    pinned, p, p2 = _pinned(lam, l20, l2)
    if not pinned.size:
        return d2, l2
    film = one[0]
    slack = film.material.planar(p, p2, 1, False)[1] - one[1].min_stress_Pa
    on = slack <= 0
    d2 = np.array(d2)
    d2.ravel()[pinned[on]] = (film.permittivity_F_per_m * p * p * p2 * p2 * p * slack)[on]
    return d2, l2  # (lambda2 is that width already)


def _free_curve_sq(m: Membrane, name, lam, bounds, force=None):
    """A limit's D^2 [C^2/m^4] at driven stretches lam where lambda2 is free (:func:`_free_curve`)."""
    return _free_curve(m, name, lam, bounds, force)[0]


def _free_curve_sq_derivative(m: Membrane, name, lam, bounds, force=None, step=1e-6, known=None):
    """d/dlam of :func:`_free_curve_sq` [C^2/m^4] along the curve, from its lambda2 alone (no second root search):
    d(D^2)/dl1 = eps (2 l1 l2^3 W_2 + l1^2 l2^3 W_12 + (3 l1^2 l2^2 W_2 + l1^2 l2^3 W_22) l2'), with
    l2' = -r_1 / r_2 (r: the limit's residual, its partial derivatives in closed form from W's second
    derivatives, or for the instability, whose residual holds them already, by central differences of relative
    ``step``); where the uncharged strip is slack, the derivative of eps l1^2 (W_1(l1, l1^-1/2) - s_min).
    0 where the curve is not finite (or folds: r_2 = 0). known: the curve's (D^2, lambda2) at lam, when found."""
    lam = np.asarray(lam, dtype=float)
    mat, eps = m.material, m.permittivity_F_per_m
    if known is None or (name == OUTPUT_VOLTAGE and np.isnan(bounds.output_voltage_V).all()):
        d2, l2, residual, order = _free_curve(m, name, lam, bounds, force)
    else:
        (d2, l2), (residual, order) = known, _free_residual(m, name, bounds, force)
    if residual is None:
        return np.zeros(np.shape(d2))
    finite = np.isfinite(d2) & np.isfinite(l2)
    l2f = np.where(finite, l2, 1.0)
    shape = np.broadcast_shapes(lam.shape, l2f.shape)
    l1 = np.broadcast_to(lam, shape)
    h1, h2 = step * l1, step * l2f

    def r(x1, x2):
        return residual(x1, x2, mat.planar(x1, x2, order, False))

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        w = mat.planar(l1, l2f, 2, False)
        partials = _free_residual_partials(m, name, bounds)
        if partials is not None:
            r1, r2 = partials(l1, l2f, w)
        else:
            r1 = (r(l1 + h1, l2f) - r(l1 - h1, l2f)) / (2.0 * h1)
            r2 = (r(l1, l2f + h2) - r(l1, l2f - h2)) / (2.0 * h2)
        l20 = m.loading.uncharged_transverse(l1)
        pinned = l2f == l20
        d_l20 = -0.5 * l20 * l20 * l20  # (d l1^-1/2 / d l1)
        dl2 = np.where(pinned, d_l20, -r1 / r2)  # a root pinned at the start follows the uncharged width
        cube = l2f * l2f * l2f
        d = eps * (2.0 * l1 * cube * w[2] + l1 * l1 * cube * w[4]
                   + (3.0 * l1 * l1 * l2f * l2f * w[2] + l1 * l1 * cube * w[5]) * dl2)
        if name == TENSION:  # slack only where pinned at the uncharged width (:func:`_slack_tension`): w is there
            slack = np.where(pinned, w[1] - bounds.min_stress_Pa, 1.0)
            d_slack = eps * (2.0 * l1 * slack + l1 * l1 * (w[3] + d_l20 * w[4]))
            d = np.where(slack <= 0, d_slack, d)
            finite = finite | (slack <= 0)
    d = np.where(finite, d, 0.0)
    return np.where(np.isfinite(d), d, 0.0)


# --- the table --------------------------------------------------------------------------------


def _once(cache, key, compute):
    """compute(), once per :func:`curves_sq` (or derivative) call when a cache is kept (both tension rows
    read the same evaluation of the material)."""
    if cache is None:
        return compute()
    if key not in cache:
        cache[key] = compute()
    return cache[key]


def material_at(m: Membrane, lam, derivatives=False) -> dict:
    """The material's evaluations the tension rows read at stretches lam where lambda2 is clamped: a cache for
    :func:`curves_sq` and, with ``derivatives`` (from the same one evaluation), :func:`curves_sq_derivative` at
    the same stretches. :func:`cache_take` gives the part of a subset of the designs."""
    if not derivatives:
        return {"w": m.loading.stresses(m.material, lam)}
    dw = m.loading.stresses_and_derivatives(m.material, lam)
    return {"w": dw[:2], "dw": dw}


class _Taken:
    """The arrays of a cache entry for the designs idx (the design axis last), each taken when it is first read
    (a slope reads one of them; np.take: four times as fast as a fancy index)."""

    def __init__(self, arrays, idx, got=None):
        self._arrays, self._idx, self._got = arrays, idx, {} if got is None else got

    def __len__(self):
        return len(self._arrays)

    def __getitem__(self, k):
        if isinstance(k, slice):  # (a leading slice keeps its indices: it shares what is taken)
            start, _, step = k.indices(len(self._arrays))
            return _Taken(self._arrays[k], self._idx, self._got if start == 0 and step == 1 else None)
        k = range(len(self._arrays))[k]  # (an index of this entry: negative ones counted from its end)
        if k not in self._got:
            self._got[k] = np.take(self._arrays[k], self._idx, axis=-1)
        return self._got[k]

    def __iter__(self):
        return (self[i] for i in range(len(self)))


def cache_take(cache: dict, idx) -> dict:
    """A :func:`material_at` cache of the designs idx (the design axis last), each array taken when read."""
    out = {k: _Taken(v, idx) for k, v in cache.items() if k != "w" or "dw" not in cache}
    if "dw" in out:  # (W_1, W_2 shared with the derivatives' entry: each taken once)
        out["w"] = out["dw"][:2]
    return out


def _stresses(m, lam, cache):
    return _once(cache, "w", lambda: m.loading.stresses(m.material, lam))


def _tension(m, lam, b, cache=None):
    return tension_boundary_sq(m, lam, b.min_stress_Pa, _stresses(m, lam, cache)[0])


def _stress_derivatives(m, lam, cache):
    return _once(cache, "dw", lambda: m.loading.stresses_and_derivatives(m.material, lam))


def _tension_d(m, lam, b, cache=None, d2=None):
    return tension_boundary_sq_derivative(m, lam, b.min_stress_Pa, _stress_derivatives(m, lam, cache), d2)


def _transverse(m, lam, b, cache=None):
    return transverse_tension_boundary_sq(m, lam, b.min_stress_Pa, _stresses(m, lam, cache)[1])


def _transverse_d(m, lam, b, cache=None, d2=None):
    return transverse_tension_boundary_sq_derivative(m, lam, b.min_stress_Pa, _stress_derivatives(m, lam, cache), d2)


def _breakdown(m, lam, b, cache=None):
    return breakdown_boundary_sq(m, lam, b.breakdown_safety)


def _breakdown_d(m, lam, b, cache=None, d2=None):
    return breakdown_boundary_sq_derivative(m, lam, b.breakdown_safety)


def _output(m, lam, b, cache=None):
    if np.isnan(b.output_voltage_V).all():  # no output battery: skip evaluating the curve
        return np.full(np.broadcast_shapes(np.shape(lam), np.shape(b.output_voltage_V)), np.inf)
    return output_voltage_boundary_sq(m, lam, b.output_voltage_V)


def _output_d(m, lam, b, cache=None, d2=None):
    return output_voltage_boundary_sq_derivative(m, lam, b.output_voltage_V)


def _emi(m, lam, b, cache=None):
    if m.loading.free_in_stability and not m.loading.free:  # a traced width: the control from the bounds
        return emi_boundary_sq(m, lam, getattr(b, "force_control", None))
    return emi_boundary_sq(m, lam)


def _emi_d(m, lam, b, cache=None, d2=None):
    return emi_boundary_sq_derivative(m, lam)


#: The charge limits, in the order of the rows of :func:`curves_sq`.
CHARGE_LIMITS = (
    ChargeLimit(TENSION, _tension, _tension_d),
    ChargeLimit(BREAKDOWN, _breakdown, _breakdown_d),
    ChargeLimit(OUTPUT_VOLTAGE, _output, _output_d),
    ChargeLimit(TRANSVERSE_TENSION, _transverse, _transverse_d, clamped_only=True),
    ChargeLimit(INSTABILITY, _emi, _emi_d, force_only=True),
)
CHARGE_LIMIT_NAMES = tuple(c.name for c in CHARGE_LIMITS)
#: rows of :func:`curves_sq` that can end an open circuit (instability cannot: the charge is held)
OPEN_CIRCUIT_EVENTS = len(CHARGE_LIMITS) - 1
#: the row of each limit
ROW = {c.name: k for k, c in enumerate(CHARGE_LIMITS)}


def curves_sq(membrane: Membrane, bounds, lam, force=None, rows: int = OPEN_CIRCUIT_EVENTS,
              tension_offset_Pa=0.0, only=None, transverse_offset_Pa=None, widths=None, cache=None):
    """The first ``rows`` charge limits' D^2 [C^2/m^4] at stretches lam (design axis last), stacked on a new
    first axis in the order of :data:`CHARGE_LIMITS`; inf for a limit that does not count (no phi_out, a
    free lambda2, the instability outside force control). ``bounds``: ``legs.BoundaryLimits``; force:
    per design, under force control; tension_offset_Pa: a stress the film carries besides its own
    (viscoelastic branches) along 1, which lowers s_min by as much in the tension limit, and
    transverse_offset_Pa along 2 for the transverse one (default: the same); only: the rows to evaluate
    (the others inf), when a caller needs a few; widths: a dict that gets each row's lambda2 where it is free
    (by its row's index; what a slope along the curve reads, :meth:`ChargeLimit.slope`); cache: the
    material's evaluations at lam where lambda2 is clamped (:func:`material_at`), when the caller has them."""
    lam = np.asarray(lam, dtype=float)
    shape = np.broadcast(lam, bounds.min_stress_Pa, tension_offset_Pa).shape  # (np.broadcast_shapes: 4 times dearer)
    out = np.empty((rows,) + shape)
    transverse_bounds = None
    if transverse_offset_Pa is not None:
        from dataclasses import replace

        transverse_bounds = replace(bounds, min_stress_Pa=bounds.min_stress_Pa - transverse_offset_Pa)
    if np.ndim(tension_offset_Pa) or tension_offset_Pa:  # (an array, or a number that is not zero)
        from dataclasses import replace

        bounds = replace(bounds, min_stress_Pa=bounds.min_stress_Pa - tension_offset_Pa)
    transverse_bounds = bounds if transverse_bounds is None else transverse_bounds
    # both tension rows from one evaluation of the material
    cache = ({} if cache is None else cache) if membrane.loading.clamped else None
    free = membrane.loading.free_in_stability
    if free and force is not None:  # the instability of a free lambda2 reads the control from its bounds
        from dataclasses import replace

        bounds = replace(bounds, force_control=force)
    for k, c in enumerate(CHARGE_LIMITS[:rows]):
        by_force = c.force_only and not free  # a free lambda2 is a free variable under either control
        if (only is not None and k not in only) or not c.applies(membrane) or (
                by_force and (force is None or not np.asarray(force).any())):
            out[k] = np.inf
        elif by_force:
            out[k] = np.where(force, c.curve_sq(membrane, lam, bounds, cache), np.inf)
        else:
            row_widths = {} if widths is not None else None
            out[k] = c.curve(membrane, lam, transverse_bounds if c.name == TRANSVERSE_TENSION else bounds, cache,
                             row_widths)
            if row_widths and np.shape(row_widths[c.name]) == shape:
                widths[k] = row_widths[c.name]
    return out


def curves_sq_offset_slopes(membrane: Membrane, lam, rows: int = OPEN_CIRCUIT_EVENTS):
    """How the first ``rows`` rows of :func:`curves_sq` move with its offsets where lambda2 follows lambda1 (every
    loading but a free width), which they do linearly: (d/d tension_offset_Pa, d/d transverse_offset_Pa), each
    (rows, ...) [C^2/m^4 per Pa], zero for a row that reads neither or does not apply; None where lambda2 is free
    (its rows are roots, not linear)."""
    if membrane.loading.free:
        return None
    lam = np.asarray(lam, dtype=float)
    along, across = np.zeros((rows,) + lam.shape), np.zeros((rows,) + lam.shape)
    if ROW[TENSION] < rows:  # eps a^2 lambda1 (W_1 - s_min + offset)
        along[ROW[TENSION]] = tension_boundary_sq(membrane, lam, 0.0, np.ones(lam.shape))
    if ROW[TRANSVERSE_TENSION] < rows and CHARGE_LIMITS[ROW[TRANSVERSE_TENSION]].applies(membrane):
        across[ROW[TRANSVERSE_TENSION]] = transverse_tension_boundary_sq(membrane, lam, 0.0, np.ones(lam.shape))
    return along, across


def curve_sq(membrane: Membrane, bounds, lam, row: int):
    """The row ``row`` of :func:`curves_sq` alone (no rows of inf beside it) [C^2/m^4]."""
    return curves_sq(membrane, bounds, lam, rows=row + 1, only={row})[row]


def _row_table(membrane: Membrane, bounds, lam, row: int, force=None):
    """(the table of the row ``row`` of :func:`curves_sq` at stretches lam, the film as one design) where the row is a
    free width's first root of one film and one table holds the stretches; None otherwise (force: the control,
    default the bounds')."""
    if not membrane.loading.free or CHARGE_LIMITS[row].name == OUTPUT_VOLTAGE:
        return None
    lam = np.asarray(lam, dtype=float)
    one = _one_film(membrane, lam, bounds, getattr(bounds, "force_control", None) if force is None else force)
    if one is None:
        return None
    material, residual, order, exact, key = _one_film_curve(one, CHARGE_LIMITS[row].name)
    table = membrane.loading.root_table(material, lam, residual, order, exact, key)
    return None if table is None else (table, one)


def curve_found_alike(membrane: Membrane, bounds, lam, row: int) -> bool:
    """Whether the row ``row`` of :func:`curves_sq` at stretches lam is found as it would be for any part of these
    designs: not a free width's first root (a closed form, or the output voltage's search, point by point), or one
    read from its curve's table (one film). False where the designs' roots come from the exact search (several
    films, stretches beyond one table), which a part of one film would read from its table instead (to rounding)."""
    if not membrane.loading.free or CHARGE_LIMITS[row].name == OUTPUT_VOLTAGE:
        return True
    return _row_table(membrane, bounds, lam, row) is not None


def curve_sq_estimate(membrane: Membrane, bounds, lam, row: int, force=None):
    """The row ``row`` of :func:`curves_sq` where lambda2 is free, estimated from its curve's table with no root
    polished (:meth:`RootTable.charge_estimate`): (D^2 [C^2/m^4], its relative error bound, inf where the table
    gives none); None where there is no table (a prescribed lambda2, designs of several films, a curve that is no
    first root: the output voltage's, or stretches no one table holds). force: the control, default the bounds'."""
    found = _row_table(membrane, bounds, lam, row, force)
    if found is None:
        return None
    table, one = found
    q, err = table.charge_estimate(np.asarray(lam, dtype=float))
    return float(np.ravel(one[0].permittivity_F_per_m)[0]) * q, err


def curves_sq_derivative(membrane: Membrane, bounds, lam, rows: int = OPEN_CIRCUIT_EVENTS, only=None, cache=None):
    """d/dlam of the rows of :func:`curves_sq` [C^2/m^4] (0 where a limit does not count; only: the rows to
    evaluate, the others 0; cache: as :func:`curves_sq`'s)."""
    lam = np.asarray(lam, dtype=float)
    out = np.empty((rows,) + np.broadcast_shapes(lam.shape, np.shape(bounds.min_stress_Pa)))
    cache = ({} if cache is None else cache) if membrane.loading.clamped else None
    for k, c in enumerate(CHARGE_LIMITS[:rows]):
        out[k] = c.slope(membrane, lam, bounds, cache) if c.applies(membrane) and (only is None or k in only) else 0.0
    return out


def state_limit_names(membrane: Membrane) -> tuple[str, ...]:
    """The limits a state of this film is checked against (instability counted under force control only,
    and always where lambda2 is free: :func:`instability_counts`)."""
    names = [BREAKDOWN, TENSION]
    if membrane.loading.clamped:
        names.append(TRANSVERSE_TENSION)
    return tuple(names) + (INSTABILITY, RUPTURE)


# --- margins of a state (arrays broadcast) ------------------------------------------------


def breakdown_ratio(membrane: Membrane, lam, D, safety=1.0):
    """E_B(lambda_eq) / (safety * E): above 1 within the limit, inf with no charge [-]."""
    lam, D = np.asarray(lam, dtype=float), np.asarray(D, dtype=float)
    E = np.abs(membrane.true_field(lam, D))
    with np.errstate(divide="ignore"):
        return np.where(E > 0, membrane.breakdown_field(lam, D) / (safety * np.where(E > 0, E, 1.0)), np.inf)


def tension_margin(membrane: Membrane, lam, D, min_stress_Pa=0.0):
    """s1 - s_min [Pa]: non-negative within the limit."""
    lam, D = np.asarray(lam, dtype=float), np.asarray(D, dtype=float)
    return membrane.nominal_stress(lam, D) - min_stress_Pa


def transverse_tension_margin(membrane: Membrane, lam, D, min_stress_Pa=0.0):
    """s2 - s_min [Pa]: non-negative within the limit (a clamped lambda2)."""
    lam, D = np.asarray(lam, dtype=float), np.asarray(D, dtype=float)
    return membrane.transverse_stress(lam, D) - min_stress_Pa


def instability_counts(membrane: Membrane, force):
    """Where the instability fails a design: under force control, and always where lambda2 is free."""
    force = np.asarray(force, bool)
    return force | membrane.loading.free_in_stability


def emi_ratio(membrane: Membrane, lam, D, force=None):
    """D_EMI(lam) / D: above 1 stable under voltage control, inf with no charge, 0 where no state is stable
    there, with no charge either (D_EMI^2 < 0: W'' <= 0, or a pressure past its limit point) [-] (force: per
    design, under force control; where lambda2 is free the criterion depends on it)."""
    lam, D = np.asarray(lam, dtype=float), np.asarray(D, dtype=float)
    d2 = emi_boundary_sq(membrane, lam, force)
    D = np.abs(D)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(D > 0, np.sqrt(np.maximum(d2, 0.0)) / np.where(D > 0, D, 1.0), np.inf)
    return np.where(d2 < 0, 0.0, ratio)


def emi_ratio_least(membrane: Membrane, lam, D, force=None, tolerance=BOUNDARY_RTOL, D_error=None, exact_D=None):
    """:func:`emi_ratio` at a leg's samples, (points, designs), exact wherever a verdict with this tolerance reads
    it: where it may be below 1 + |tolerance|, and wherever it may be the design's least. Elsewhere, where lambda2
    is free and the designs are one film, it is the estimate of the curve's table (:meth:`RootTable.charge_estimate`,
    within its error bound: typically 1e-11, up to about 1e-5 near a locking stretch), with no root polished
    there (along a leg at one stretch, lam (1, designs), exact everywhere: one root per design); nan where D is (no
    state); as :func:`emi_ratio` in every other case. D_error, exact_D: D are estimates within this relative error
    (broadcasting against them), ``exact_D(rows, cols)`` the displacements exactly at those samples (``Leg.screen``):
    the ratio is then exact where it is read exactly as if D had been."""
    lam, D = np.asarray(lam, dtype=float), np.asarray(D, dtype=float)
    shape = np.broadcast_shapes(lam.shape, D.shape)

    def exactly():  # (D itself where it is no estimate, else every sample's exact displacement)
        if D_error is None:
            return D
        rows, cols = np.indices(shape).reshape(2, -1)
        return exact_D(rows, cols).reshape(shape)

    if not membrane.loading.free or membrane.port.pressure_driven or np.ndim(lam) != 2:
        return emi_ratio(membrane, lam, exactly(), force)
    if lam.shape[0] == 1:  # a leg at one stretch (lam (1, designs)): its curve's charge is one exact value per design
        D = exactly()
        return np.where(np.isnan(np.broadcast_to(D, shape)), np.nan, emi_ratio(membrane, lam, D, force))
    lam_b, D_b = np.broadcast_to(lam, shape), np.abs(np.broadcast_to(D, shape))
    est = curve_sq_estimate(membrane, None, lam_b, ROW[INSTABILITY], force)
    if est is None:
        return emi_ratio(membrane, lam, exactly(), force)
    d2, err = est
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = np.sqrt(d2) / D_b
        e = 0.5 * err + 1e-15  # (the square root's relative error)
        if D_error is not None:  # (and D's: the two relative errors compound)
            e = e + D_error + e * D_error
        # (no charge where the curve's is surely positive: inf, as emi_ratio has it)
        known = (err < 1e-3) & (d2 > 0) & (np.isfinite(ratio) | (D_b == 0)) & (e < 1e-3)
        lo, hi = ratio * (1.0 - e), ratio * (1.0 + e)
    least = np.min(np.where(known, hi, np.inf), axis=0)
    # a sample that repeats the one before it (a leg of no length) takes its value from it
    same = np.zeros(shape, bool)
    same[1:] = (lam_b[1:] == lam_b[:-1]) & (D_b[1:] == D_b[:-1])
    # (no state at all, D nan: nan, which the slacks make the least of all)
    need = (~known | (lo < 1.0 + abs(tolerance)) | (lo <= least[None, :])) & ~same & ~np.isnan(D_b)
    out = np.where(known, ratio, np.nan)
    rows, cols = np.nonzero(need)
    if rows.size:
        f = None if force is None else np.broadcast_to(np.asarray(force, bool), (shape[1],))[cols]
        D_need = np.broadcast_to(D, shape)[rows, cols] if D_error is None else exact_D(rows, cols)
        out[rows, cols] = emi_ratio(membrane.take(cols), lam_b[rows, cols], D_need, f)
    for k in np.flatnonzero(same.any(axis=1)):
        out[k] = np.where(same[k], out[k - 1], out[k])
    return out


def fixed_charge_ratio(membrane: Membrane, lam, D):
    """The stability margin of pressure-held states with their charge held (an open circuit; MODEL.md section
    10) [-]: their stiffness A - B D^2 (``ports.fixed_charge_stiffness``) is positive below D_S^2 = A / B where
    the charge softens the film (B > 0; ratio D_S / D) and above it where the charge stiffens it (B < 0; ratio
    D / D_S). Above 1 within the limit, inf where every charge is stable, 0 where none is."""
    from .ports import fixed_charge_stiffness

    lam, D = np.asarray(lam, dtype=float), np.abs(np.asarray(D, dtype=float))
    A, B = fixed_charge_stiffness(membrane, lam)
    with np.errstate(divide="ignore", invalid="ignore"):
        ds2 = A / B
        softens = np.where(ds2 > 0, np.sqrt(np.abs(ds2)) / D, 0.0)  # D = 0: inf, stable
        stiffens = np.where(ds2 > 0, D / np.sqrt(np.abs(ds2)), np.inf)
    ratio = np.where(B > 0, softens, np.where(B < 0, stiffens, np.where(A > 0, np.inf, 0.0)))
    # no charge: stable unless the film softens (A = 0: a diaphragm flat in an unstretched frame, whose
    # potential has a quartic minimum there; as emi_ratio has it)
    ratio = np.where(D == 0, np.where(A >= 0, np.inf, 0.0), ratio)
    return np.where(np.isnan(ratio), 0.0, ratio)


def instability_ratio(membrane: Membrane, lam, D, force=None, charge_held=False):
    """The instability margin of states (lam, D) as they are held [-]: :func:`fixed_charge_ratio` for a
    balloon's or a diaphragm's states that no voltage source holds (``charge_held``), :func:`emi_ratio`
    (held at a voltage: the stricter) otherwise; above 1 within the limit."""
    if charge_held and membrane.port.pressure_driven:
        return fixed_charge_ratio(membrane, lam, D)
    return emi_ratio(membrane, lam, D, force)


def rupture_ratio(membrane: Membrane, lam, D=None):
    """lam_rupture / max(lambda1, lambda2): above 1 within the limit, inf when the material gives none [-]
    (D: the states' charge, where lambda2 is free; lambda2 <= lambda1 there while the strip is in tension)."""
    lam = np.asarray(lam, dtype=float)
    if membrane.loading.symmetric:
        return membrane.rupture_stretch / lam
    if membrane.loading.free:
        return membrane.rupture_stretch / np.maximum(lam, membrane.transverse_stretch(lam, D))
    return membrane.rupture_stretch / np.maximum(lam, membrane.transverse_stretch(lam))

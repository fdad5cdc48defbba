"""Loading modes: how the transverse stretch follows from the driven one (MODEL.md section 9).

A planar film has principal stretches ``lambda1`` (driven: "the stretch" of a cycle), ``lambda2``
(transverse, in plane) and ``lambda3 = 1 / (lambda1 lambda2)`` (incompressible). A loading mode says
how ``lambda2`` follows from ``lambda1``; this module alone knows it. Everything else reads the mode
through a few quantities per driven stretch ``l1``:

- the areal stretch ``a = l1 l2`` (capacitance ``eps a^2 A0 / L3``, true field ``D / (eps a)``, Maxwell
  energy ``D^2 / (2 eps a^2)``) and its first two derivatives in ``l1``;
- the strain energy along the mode ``W(l1) = W(l1, l2(l1))`` and its derivatives: the work conjugate
  ``W' = W_1 + W_2 l2'`` (mechanical work per volume ``dw = s1 dl1 + s2 dl2``) and ``W''``;
- the partial stresses ``W_1``, ``W_2`` and their derivatives along the mode (the tension limits);
- whether the transverse direction is held by the rig (its loss of tension is then a limit).

Two modes prescribe ``l2`` as a function of ``l1`` (the charge does not move it): equal-biaxial
(``l2 = l1``, the seed's) and pure shear (``l2`` fixed at the transverse stretch). A new such mode is a
subclass giving :meth:`Loading.transverse` (``l2``, ``l2'``, ``l2''``) and registered with
:func:`register_loading`; the closed forms it offers (:meth:`Loading.areal_exponent`,
:meth:`Loading.tension_work`) are optional, quadrature stands in for them.

In the uniaxial mode nothing holds the width (``free``): ``l2`` solves ``s2 = 0`` at every state, so it
depends on the charge too (:meth:`Uniaxial.transverse_at`). Along ``s2 = 0`` the displacement follows
from the two stretches, ``D^2 = eps l1^2 l2^3 W_2(l1, l2)``, rising with ``l2`` from the uncharged
``l2 = l1^-1/2``: a limit's curve is the first ``l2`` above that where its residual changes sign
(:meth:`Uniaxial.first_root`), and energies are differences of F plus the work ``s1 dl1``.

Arrays broadcast; a mode's parameters are scalars or arrays over a batch (design axis last).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .kept import Kept
from .materials import SECOND
from .roots import find_root


def _a(x):
    return np.asarray(x, dtype=float)


@dataclass(frozen=True)
class Loading:
    """A planar loading mode with ``lambda2`` prescribed by ``lambda1`` (the base of every mode)."""

    #: the mode's name in a config (``[cycle] loading``) and in documents
    name: ClassVar[str] = ""
    #: how tables and figures name it
    label: ClassVar[str] = ""
    #: the rig holds the transverse direction: its loss of tension (s2 < s_min) is a limit
    clamped: ClassVar[bool] = False
    #: in-plane directions that work alike (s1 = s2): the equal-biaxial film's nominal stress is W'/2
    symmetric: ClassVar[bool] = False
    #: the load case of a tensile test that stretches the film this way (``deg fit``): a fit on other cases
    #: only is extrapolated
    fit_case: ClassVar[str] = ""
    #: nothing holds lambda2: it follows from s2 = 0 and moves with the charge (:meth:`transverse_at`)
    free: ClassVar[bool] = False
    #: nothing holds lambda2 in the stability test, under either mechanical control (a free width; a free width
    #: traced along a leg in time, whose lambda2 is prescribed for the rest)
    free_in_stability: ClassVar[bool] = False

    # --- what a mode gives ---------------------------------------------------------------
    def transverse(self, l1):
        """(l2, dl2/dl1, d2l2/dl1^2) at driven stretches l1 (arrays that broadcast against l1: a clamped
        lambda2 is one value per design)."""
        raise NotImplementedError

    def areal_exponent(self):
        """p where a = l1 l2 = c l1^p (closed forms along the instability curve), or None."""
        return None

    def tension_work(self, material, l1, min_stress_Pa):
        """A potential of the work per volume along the loss-of-tension curve s1 = s_min [J/m^3] (its
        difference between two stretches is the work W' - D^2 a' / (eps a^3) integrated), or None."""
        return None

    def crossings(self) -> dict:
        """Where two of the mode's limit curves are known to cross: {frozenset of two limit names: lambda1,
        per design}; a path along the lowest curve takes the corner there instead of searching for it."""
        return {}

    def take(self, idx) -> "Loading":
        return self

    @classmethod
    def build(cls, transverse_stretch=None) -> "Loading":
        """The mode from a config's design values (``[cycle] transverse_stretch``, for the modes that read it)."""
        return cls()

    def parameters(self) -> dict:
        """The mode's design values (document keys), per design or scalars."""
        return {}

    # --- kinematics -----------------------------------------------------------------------
    def transverse_at(self, material, permittivity_F_per_m, l1, D):
        """lambda2 [-] of a state (l1, D): the prescribed one here (a free mode solves s2 = 0)."""
        return self.transverse_stretch(l1)

    def charging_displacements(self, material, permittivity_F_per_m, l1, l2):
        """D [C/m^2] of the states at fixed l1 with widths l2 where lambda2 is free (None here: the charge does
        not move a prescribed lambda2, so a charging leg is sampled in D itself)."""
        return None

    def transverse_stretch(self, l1):
        """lambda2 [-], in the shape of l1 (and of the mode's design values)."""
        l1 = _a(l1)
        l2 = _a(self.transverse(l1)[0])
        return np.broadcast_to(l2, np.broadcast_shapes(l2.shape, l1.shape))

    def areal(self, l1):
        """(a, a', a'') with a = l1 l2 the areal stretch [-]."""
        l1 = _a(l1)
        l2, d2, dd2 = self.transverse(l1)
        return l1 * l2, l2 + l1 * d2, 2.0 * d2 + l1 * dd2

    def areal_stretch(self, l1):
        """a = l1 l2 [-]: the capacitance grows as a^2, the thickness falls as 1/a."""
        l1 = _a(l1)
        return l1 * self.transverse(l1)[0]

    def breakdown_stretch(self, l1):
        """lambda_eq = sqrt(l1 l2), the equal-biaxial stretch of the same thickness [-]: where the breakdown
        field E_B is evaluated (breakdown data are a function of the thickness stretch)."""
        return np.sqrt(self.areal_stretch(l1))

    # --- the uncharged material along the mode ------------------------------------------------
    def uncharged_transverse(self, l1):
        """lambda2 of the uncharged film [-] (the prescribed one here)."""
        return self.transverse_stretch(l1)

    def _uncharged(self, l1):
        """(l2, l2', l2'') of the uncharged film along the mode: what the functions below evaluate."""
        return self.transverse(l1)

    def _planar(self, material, l1, order=2, energy=False):
        l1 = _a(l1)
        l2, d2, dd2 = self._uncharged(l1)
        return l1, l2, d2, dd2, material.planar(l1, l2, order, energy)

    def energy(self, material, l1):
        """W(l1, l2(l1)) [J/m^3]."""
        return self._planar(material, l1, 0, True)[4][0]

    def work_stress(self, material, l1):
        """W' = dW/dl1 along the mode = W_1 + W_2 l2' [Pa]: the uncharged film's work conjugate."""
        _, _, d2, _, w = self._planar(material, l1, 1)
        return w[1] + w[2] * d2

    def work_stiffness(self, material, l1):
        """W'' = W_11 + 2 W_12 l2' + W_22 l2'^2 + W_2 l2'' [Pa]."""
        _, _, d2, dd2, w = self._planar(material, l1)
        return w[3] + 2.0 * w[4] * d2 + w[5] * d2 * d2 + w[2] * dd2

    def stress(self, material, l1):
        """W_1, the uncharged film's nominal stress along 1 [Pa]."""
        return self._planar(material, l1, 1)[4][1]

    def stress_derivative(self, material, l1):
        """d W_1 / dl1 along the mode = W_11 + W_12 l2' [Pa]."""
        _, _, d2, _, w = self._planar(material, l1)
        return w[3] + w[4] * d2

    def transverse_stress(self, material, l1):
        """W_2, the uncharged film's nominal stress along 2 [Pa]."""
        return self._planar(material, l1, 1)[4][2]

    def transverse_stress_derivative(self, material, l1):
        """d W_2 / dl1 along the mode = W_12 + W_22 l2' [Pa]."""
        _, _, d2, _, w = self._planar(material, l1)
        return w[4] + w[5] * d2

    def stresses(self, material, l1):
        """(W_1, W_2) from one evaluation of the material [Pa]."""
        w = self._planar(material, l1, 1)[4]
        return w[1], w[2]

    def stresses_and_derivatives(self, material, l1):
        """(W_1, W_2, dW_1/dl1, dW_2/dl1) along the mode from one evaluation of the material [Pa]."""
        _, _, d2, _, w = self._planar(material, l1, 2)
        return w[1], w[2], w[3] + w[4] * d2, w[4] + w[5] * d2

    def max_stretch(self, material):
        """The largest driven stretch where the material is defined along the mode (inf: none)."""
        return material.max_stretch()


@dataclass(frozen=True)
class Equibiaxial(Loading):
    """The seed's film: lambda2 = lambda1 (sections 1-8 of MODEL.md exactly). The material's own
    equal-biaxial functions give W, s_mech and s_mech' (W' = 2 s_mech)."""

    name: ClassVar[str] = "equibiaxial"
    label: ClassVar[str] = "equal-biaxial"
    symmetric: ClassVar[bool] = True
    fit_case: ClassVar[str] = "biaxial"

    def transverse(self, l1):
        l1 = _a(l1)
        return l1, 1.0 + 0.0 * l1, 0.0 * l1

    def areal(self, l1):
        l1 = _a(l1)
        return l1 * l1, 2.0 * l1, np.broadcast_to(2.0, l1.shape)  # (a'' is 2 everywhere: no array of it)

    def areal_stretch(self, l1):
        l1 = _a(l1)
        return l1 * l1

    def breakdown_stretch(self, l1):
        return _a(l1)

    def areal_exponent(self):
        return 2.0

    def tension_work(self, material, l1, min_stress_Pa):
        return 2.0 * min_stress_Pa * _a(l1)  # the work conjugate is 2 s = 2 s_min along the curve

    def energy(self, material, l1):
        return material.strain_energy(l1)

    def work_stress(self, material, l1):
        return 2.0 * material.stress(l1)

    def work_stiffness(self, material, l1):
        return 2.0 * material.stress_derivative(l1)

    def stress(self, material, l1):
        return material.stress(l1)

    def stress_derivative(self, material, l1):
        return material.stress_derivative(l1)

    transverse_stress = stress
    transverse_stress_derivative = stress_derivative

    def stresses(self, material, l1):
        s = material.stress(l1)
        return s, s

    def stresses_and_derivatives(self, material, l1):
        s, ds = material.stress(l1), material.stress_derivative(l1)
        return s, s, ds, ds


@dataclass(frozen=True)
class PureShear(Loading):
    """A strip clamped along its long edges and stretched across them: lambda2 held at the transverse
    stretch (a design value, default 1). Only direction 1 works; the clamped direction can go slack."""

    transverse_stretch_value: np.ndarray = field(default=1.0)

    name: ClassVar[str] = "pure_shear"
    label: ClassVar[str] = "pure shear"
    clamped: ClassVar[bool] = True
    fit_case: ClassVar[str] = "planar"

    def __post_init__(self):
        object.__setattr__(self, "transverse_stretch_value", _a(self.transverse_stretch_value))

    def transverse(self, l1):
        c = self.transverse_stretch_value  # one value per design: the material's powers of it are computed once
        zero = 0.0 * c
        return c, zero, zero

    def areal(self, l1):
        l1 = _a(l1)
        c = self.transverse_stretch_value  # a = c l1: a' = c, a'' = 0 (no arithmetic on the grid for them)
        a = l1 * c
        return a, np.broadcast_to(c, a.shape), np.zeros(a.shape)

    def areal_exponent(self):
        return 1.0

    def tension_work(self, material, l1, min_stress_Pa):
        return min_stress_Pa * _a(l1)  # s1 dl1 alone, s1 = s_min along the curve

    def work_stress(self, material, l1):
        return self.stress(material, l1)  # l2' = 0: W' = W_1

    def _clamped(self, material, l1):
        # l2' = 0: the slopes along the strip are W_11 and W_12, and W_22 is never read
        return material.planar(_a(l1), self.transverse_stretch_value, 2, False, second=("11", "12"))

    def work_stiffness(self, material, l1):
        return self.stress_derivative(material, l1)

    def stress_derivative(self, material, l1):
        return self._clamped(material, l1)[3]

    def transverse_stress_derivative(self, material, l1):
        return self._clamped(material, l1)[4]

    def stresses_and_derivatives(self, material, l1):
        w = self._clamped(material, l1)
        return w[1], w[2], w[3], w[4]

    def max_stretch(self, material):
        top = material.max_stretch()
        if np.all(np.isinf(top)):
            return top
        # the locking stretch of an invariant model along the strip: I1(l1, c) - 3 reaches the equal-biaxial
        # I1 at the equal-biaxial locking stretch (I1 grows with l1 for l1 > 1)
        from .materials import planar_invariants

        c = self.transverse_stretch_value
        lock_eb = 2.0 * top**2 + top**-4.0
        lo, hi = np.ones(np.broadcast(top, c).shape), 10.0 * np.maximum(top, 1.0) * np.maximum(c, 1.0)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            past = planar_invariants(mid, c)[0][0] >= lock_eb
            lo, hi = np.where(past, lo, mid), np.where(past, mid, hi)
        return np.where(np.isinf(top), np.inf, lo)  # a design with no locking stretch has none here either

    def crossings(self) -> dict:
        # the two tensions meet where the strip is equal-biaxial: l1 W_1 - l2 W_2 = s_min (l1 - l2) holds at
        # l1 = l2 for an isotropic film, whatever s_min
        return {frozenset({"tension", "transverse_tension"}): self.transverse_stretch_value}

    def take(self, idx) -> "PureShear":
        c = self.transverse_stretch_value
        return PureShear(c[idx] if c.ndim else c)

    @classmethod
    def build(cls, transverse_stretch=None) -> "PureShear":
        return cls(1.0 if transverse_stretch is None else transverse_stretch)

    def parameters(self) -> dict:
        return {"transverse_stretch": self.transverse_stretch_value}


class NeedsCharge(RuntimeError):
    """A quantity of a free mode asked for without the state's charge (lambda2 depends on it)."""


@dataclass(frozen=True)
class Uniaxial(Loading):
    """A strip with a free width, stretched along its length: lambda2 solves s2 = 0 at every state (with
    charge it is not lambda1^-1/2), so the charge moves it. Only direction 1 works; under either mechanical
    control lambda2 is a free variable of the stability test."""

    name: ClassVar[str] = "uniaxial"
    label: ClassVar[str] = "uniaxial"
    fit_case: ClassVar[str] = "uniaxial"
    free: ClassVar[bool] = True
    free_in_stability: ClassVar[bool] = True

    #: growth of lambda2 per step of the march that brackets a curve's first root, and its largest number of
    #: steps (lambda2 up to 2^10 times the uncharged one: a width a thousand times its own is never reached, and beyond it
    #: rounding decides the residuals)
    GROW: ClassVar[float] = 2.0
    MARCH: ClassVar[int] = 10
    #: a first root at driven stretches of one film comes from a table of exact roots this far apart in lambda1
    #: (:meth:`tabulated_first_root`, :class:`RootTable`), kept where the interpolant is within TABLE_RTOL at the
    #: midpoints and the first Newton step moves it by less than TABLE_STEP_RTOL
    TABLE_STEP: ClassVar[float] = 0.01
    TABLE_RTOL: ClassVar[float] = 1e-8
    TABLE_STEP_RTOL: ClassVar[float] = 1e-9
    #: the most intervals of one table (stretches up to about 40 in one)
    TABLE_NODES: ClassVar[int] = 4096

    def transverse(self, l1):
        raise NeedsCharge("a uniaxial strip's lambda2 depends on its charge: ask with the state's D")

    def areal_stretch(self, l1):
        raise NeedsCharge("a uniaxial strip's areal stretch depends on its charge: ask with the state's D")

    def uncharged_transverse(self, l1):
        """lambda2 of the uncharged strip, l1^-1/2 (an isotropic film: s2 = 0 where lambda2 = lambda3)."""
        return 1.0 / np.sqrt(_a(l1))  # (not l1**-0.5: a power costs three times as much)

    def _uncharged(self, l1):
        r = 1.0 / np.sqrt(_a(l1))  # l1^-1/2, l1^-3/2 = r^3, l1^-5/2 = r^5 (products: a power costs three times as much)
        r3 = r * r * r
        return r, -0.5 * r3, 0.75 * (r3 * r * r)

    def work_stress(self, material, l1):
        return self.stress(material, l1)  # W_2 = 0 uncharged: W' = W_1

    def tension_work(self, material, l1, min_stress_Pa):
        return min_stress_Pa * _a(l1)  # s1 dl1 alone (s2 = 0), s1 = s_min along the curve

    def breakdown_stretch(self, l1):
        raise NeedsCharge("a uniaxial strip's breakdown stretch depends on its charge: ask with the state's D")

    def transverse_at(self, material, permittivity_F_per_m, l1, D):
        """lambda2 solving s2 = W_2 - D^2 / (eps l1^2 l2^3) = 0 [-] (D^2 = eps l1^2 l2^3 W_2 rises with l2)."""
        shape = np.broadcast_shapes(np.shape(l1), np.shape(D), np.shape(permittivity_F_per_m), material.batch_shape)
        l1, D = np.broadcast_to(_a(l1), shape), np.broadcast_to(_a(D), shape)
        target = D * D / permittivity_F_per_m
        def search(mat, x1, t):
            return self.first_root(mat, x1, lambda p, x2, w, c: c - p * p * x2**3 * w[2], order=1,
                                   sign_at_start=np.where(t > 0, 1.0, 0.0), args=(t,), pointwise=True)

        one = material.one_design()
        if one is None:
            l2 = search(material, l1, target)
        else:  # Newton's method first, the search where it gives up (at those points alone)
            l2 = self._width_by_newton(one, l1, target)
            rest = np.isnan(l2) & ~np.isnan(D)
            if rest.any():
                l2[rest] = search(one, l1[rest], target[rest])
        return np.where(np.isnan(D), np.nan, l2)  # no state (a voltage above what the strip holds): none

    def charging_displacements(self, material, permittivity_F_per_m, l1, l2):
        """D = sqrt(eps l1^2 l2^3 W_2(l1, l2)) [C/m^2]: the charge that holds the width l2 at l1 (s2 = 0), with no
        root search (a leg at fixed l1 is sampled in l2 instead of D, ``Membrane.charging_path``)."""
        l1, l2 = _a(l1), _a(l2)
        w2 = material.planar(l1, l2, 1, False)[2]
        return np.sqrt(np.maximum(permittivity_F_per_m * (l1 * l1) * (l2 * l2 * l2) * w2, 0.0))

    #: Newton's iterations for a state's width before the march and bracket take over
    NEWTON_ITERATIONS: ClassVar[int] = 12

    def _width_by_newton(self, material, l1, target):
        """lambda2 with l1^2 l2^3 W_2(l1, l2) = target (= D^2 / eps) by Newton's method on its logarithm in
        ln l2 (the product is near a power of l2), from the uncharged width (the first step on the product
        itself, which is 0 there), for one design's material; each root is then checked to be the one
        :meth:`first_root` brackets (the residual positive at every march node below it). nan where it did
        not converge or is not that root (the caller searches there) [-]."""
        x1, t = l1.ravel(), target.ravel()
        out = np.full(x1.shape, np.nan)
        start = self.uncharged_transverse(x1)
        out[t == 0] = start[t == 0]
        act = np.flatnonzero(t > 0)
        if not act.size:
            return out.reshape(l1.shape)
        lock = np.broadcast_to(self.locking_transverse(material, x1), x1.shape)
        p, tt, x0, cap = x1[act], t[act], start[act], lock[act]
        w = material.planar(p, x0, 2, False, second=("22",))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            pp = p * p
            x = x0 + tt / (pp * (x0 * x0 * x0) * w[5])
            lt = np.log(tt)
            for _ in range(self.NEWTON_ITERATIONS):
                if not act.size:
                    break
                x = np.where(np.isfinite(x) & (x > x0) & (x < cap), x, np.nan)
                w = material.planar(p, x, 2, False, second=("22",))
                xx = x * x
                h = pp * (xx * x) * w[2]
                dh = pp * xx * (3.0 * w[2] + x * w[5])
                new = x * np.exp((lt - np.log(h)) * h / (x * dh))
                done = np.abs(new - x) <= 4.0 * np.finfo(float).eps * x
                out[act[done]] = new[done]
                keep = ~done & np.isfinite(new)
                act, p, pp, tt, lt, x0, cap, x = (act[keep], p[keep], pp[keep], tt[keep], lt[keep], x0[keep], cap[keep],
                                                  new[keep])
            # the root the march brackets: the residual positive at every march node below it, not positive at
            # the first node at or above it (as first_root's march sees it, capped at the lock)
            found = np.flatnonzero(np.isfinite(out) & (t > 0))
            node = start[found] * self.GROW
            for _ in range(self.MARCH):
                if not found.size:
                    break
                xq = np.minimum(node, lock[found])
                xf = x1[found]
                positive = t[found] - xf * xf * (xq * xq * xq) * material.planar(xf, xq, 1, False)[2] > 0
                above = xq >= out[found]
                out[found[np.where(above, positive, ~positive)]] = np.nan
                go_on = ~above & positive
                found, node = found[go_on], node[go_on] * self.GROW
            out[found] = np.nan  # (beyond the march: no root there for first_root)
        return out.reshape(l1.shape)

    def locking_transverse(self, material, l1):
        """The largest lambda2 at l1 where the model is defined [-]: I1(l1, l2) below the equal-biaxial I1 at
        its locking stretch (Gent, Arruda-Boyce), a hair inside it; inf for a model that never locks."""
        top = material.max_stretch()
        if np.all(np.isinf(top)):
            return np.inf
        l1 = _a(l1)
        # l2^2 + 1 / (l1^2 l2^2) = I1_lock - l1^2 for y = l2^2: the larger root of y^2 - c y + 1 / l1^2 = 0
        c = 2.0 * top**2 + top**-4.0 - l1 * l1
        disc = c * c - 4.0 / (l1 * l1)
        with np.errstate(invalid="ignore"):
            y = 0.5 * (c + np.sqrt(np.maximum(disc, 0.0)))
        lock = np.where((c > 0) & (disc >= 0), np.sqrt(y) * (1.0 - 1e-9), 0.0)
        return np.where(np.isinf(top), np.inf, lock)

    def runaway_transverse(self, material, l1):
        """lambda2 where a strip held at l1 and a voltage runs away (its voltage peaks as the charge rises):
        the first root of W_22 - W_2 / l2, the Hessian of F - phi D / L3 over (l2, D) reduced over D [-]; inf
        where it never does (a neo-Hookean strip: 4 mu / (l1^2 l2^4) > 0)."""
        def residual(x1, x2, w):
            return w[5] - w[2] / x2

        one = material.one_design()
        if one is not None and np.ndim(l1):  # one material: a function of l1 alone, from a table of it
            key = ("runaway", one.spec, tuple((k, _a(v).tobytes()) for k, v in sorted(one.params.items())))
            l2, _ = self.tabulated_first_root(one, l1, residual, 2, lambda x: self.first_root(
                one, x, residual, order=2, pointwise=True), key)
            return l2
        return self.first_root(material, l1, residual, order=2, pointwise=True)

    def voltage_transverse(self, material, l1, k):
        """lambda2 where the strip at l1 first reaches the voltage phi with k = eps phi^2 l1^2 / L3^2: the root
        of k l2 = W_2 (phi^2 = L3^2 W_2 / (eps l1^2 l2)) below the runaway, where phi rises with the charge [-];
        inf where phi is above the most the strip holds there."""
        top = self.runaway_transverse(material, l1)
        return self.first_root(material, l1, lambda x1, x2, w, k: k * x2 - w[2], order=1, upper=top, args=(k,),
                               pointwise=True)

    def first_root(self, material, l1, residual, order=2, sign_at_start=None, upper=None, args=(), pointwise=False):
        """The smallest lambda2 >= l1^-1/2 where ``residual(l1, l2, w, *args)`` (w: ``material.planar(l1, l2,
        order)``; args: arrays broadcast against l1) falls from positive to not positive, per point of l1 [-];
        l1^-1/2 where it is not positive there, inf where it stays positive (up to ``upper``, per point, when
        given: a residual that may dip below zero over a window narrower than the march only below it). A march
        by GROW brackets it, ``core.roots`` refines it to rounding. ``pointwise``: the residual reads nothing
        of the batch but its arguments, so where the designs share one material only the points still open
        are evaluated (else the whole grid, the material's parameters broadcast over it)."""
        l1 = _a(l1)
        one = material.one_design() if pointwise else None
        if one is not None:
            shape = np.broadcast_shapes(l1.shape, np.shape(upper), material.batch_shape, *(np.shape(a) for a in args))
            x1 = np.broadcast_to(l1, shape).ravel()
            flat = [np.broadcast_to(_a(a), shape).ravel() for a in args]

            def at(x, j):
                p = x1[j]
                return np.broadcast_to(residual(p, x, one.planar(p, x, order, False), *(a[j] for a in flat)), x.shape)

            l1, material = x1, one
        else:
            x0 = self.uncharged_transverse(l1)
            shape = np.broadcast_shapes(l1.shape, np.shape(residual(l1, x0, material.planar(l1, x0, order, False),
                                                                    *args)))
            x1 = np.broadcast_to(l1, shape)

            def at(x, j):
                # the residual on the whole grid (its material parameters broadcast over it), the other
                # points held at their bracket's top
                grid = hi.reshape(shape).copy()
                grid.ravel()[j] = x
                return np.broadcast_to(residual(x1, grid, material.planar(x1, grid, order, False), *args),
                                       shape).ravel()[j]

            l1 = x1.ravel()
        lo = self.uncharged_transverse(l1)
        cap = np.full(lo.shape, np.inf) if upper is None else np.broadcast_to(_a(upper), shape).ravel()
        cap = np.minimum(cap, np.broadcast_to(self.locking_transverse(material, x1), x1.shape).ravel())
        hi = lo.copy()  # (the whole-grid residual holds the points it does not ask at their bracket's top)
        every = np.arange(lo.size)
        f_lo = at(lo, every).copy()
        out = np.where(f_lo > 0, np.inf, lo)
        f_hi = f_lo.copy()
        open_ = np.flatnonzero(f_lo > 0)  # not yet bracketed
        for _ in range(self.MARCH):
            if not open_.size:
                break
            x = np.minimum(hi[open_] * self.GROW, cap[open_])
            fx = at(x, open_)
            lo[open_], f_lo[open_] = hi[open_], f_hi[open_]
            hi[open_], f_hi[open_] = x, fx
            open_ = open_[(fx > 0) & (x < cap[open_])]
        bracketed = np.flatnonzero((f_lo > 0) & (f_hi <= 0))
        if bracketed.size:
            out[bracketed] = find_root(lambda x, j: at(x, bracketed[j]), lo[bracketed], hi[bracketed],
                                       fa=f_lo[bracketed], fb=f_hi[bracketed], xtol=0.0)
        out = out.reshape(shape)
        if sign_at_start is not None:  # a residual that is 0 at the start and positive above it: the start
            out = np.where(np.asarray(sign_at_start) > 0, out, self.uncharged_transverse(x1.reshape(shape)))
        return out

    def tabulated_first_root(self, material, l1, residual, order, exact, key):
        """:meth:`first_root` of ``residual(l1, l2, w)`` at driven stretches of one film (the material's
        parameters and the residual's the same at every point, so the root is a function of l1 alone), from a
        :class:`RootTable` of it (``exact``: the first roots at 1-D points). ``key``: what the residual reads
        (its film, its bounds, its limit), under which this process keeps the table for the next call (an
        optimiser's every generation, a sweep's every chunk), extended where a call reaches beyond it. The
        table's nodes are the multiples of TABLE_STEP, so a stretch's root does not depend on which calls came
        before. Returns (the roots [-], W_2 at them where the table gave them, else nan [Pa]: :meth:`RootTable.roots`;
        None where the table gave none)."""
        l1 = _a(l1)
        table = self.root_table(material, l1, residual, order, exact, key)
        if table is None:
            return exact(l1), None
        return table.roots(material, l1, residual, order, exact)

    def root_table(self, material, l1, residual, order, exact, key) -> "RootTable | None":
        """The :class:`RootTable` of :meth:`tabulated_first_root` that holds the stretches l1 (kept under ``key``, made
        or extended where it does not hold them); None where there is none (no finite stretch, or stretches too
        far apart for one table)."""
        q = _a(l1).ravel()
        lo, hi = (np.fmin.reduce(q), np.fmax.reduce(q)) if q.size else (np.nan, np.nan)  # (fmin, fmax: nan ignored)
        if not (lo > 0 and np.isfinite(hi)):  # (a stretch not positive, or infinite: the range of the others)
            fin = np.isfinite(q) & (q > 0)
            if not fin.any():
                return None
            lo, hi = q[fin].min(), q[fin].max()
        # a node beyond each end: every stretch lies inside its own call's table, whatever the rounding of
        # q / TABLE_STEP (so a stretch gets the same root from every table that holds it)
        k0 = max(int(np.floor(lo / self.TABLE_STEP)) - 1, 1)
        k1 = int(np.ceil(hi / self.TABLE_STEP)) + 1
        if k1 - k0 > self.TABLE_NODES:  # (stretches too far apart for one table: the same every time)
            return None
        table = _TABLES.get(key)
        if table is None or not (table.k0 <= k0 and k1 <= table.k1):
            if table is not None and max(k1, table.k1) - min(k0, table.k0) <= self.TABLE_NODES:
                k0, k1 = min(k0, table.k0), max(k1, table.k1)  # the one kept, extended
            table = RootTable.build(self, material, residual, order, exact, k0, k1)
            _TABLES.put(key, table)
        return table

    def max_stretch(self, material):
        top = material.max_stretch()
        if np.all(np.isinf(top)):
            return top
        # I1(l1, l1^-1/2) reaches the equal-biaxial I1 at the equal-biaxial locking stretch
        lock_eb = 2.0 * top**2 + top**-4.0
        lo, hi = np.ones(np.shape(top)), 10.0 * np.maximum(top, 1.0) ** 2
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            past = mid**2 + 2.0 / mid >= lock_eb
            lo, hi = np.where(past, lo, mid), np.where(past, mid, hi)
        return np.where(np.isinf(top), np.inf, lo)


@dataclass(frozen=True)
class RootTable:
    """A free width's limit curve, lambda2(lambda1), for one film (:meth:`Uniaxial.tabulated_first_root`):
    exact first roots at the stretches k TABLE_STEP for k = k0 .. k1, their slopes -r_1 / r_2 (times the
    step) and r_2 from the residual's partial derivatives, and which intervals are regular (a finite root
    above the uncharged width at both ends, or at it where the residual vanishes there, the midpoint's exact
    root met by the cubic Hermite interpolant to TABLE_RTOL). A point of a regular interval gets the
    interpolant polished by Newton's method (r_2 interpolated), kept where the first step is below
    TABLE_STEP_RTOL and a step's error (its size times r_2's relative error, measured at the interval's
    midpoint: about 1e-5, more near a lock) is below rounding, after one step or two. Every other point: the
    exact root."""

    k0: int
    k1: int
    step: float
    step_rtol: float
    y: np.ndarray
    dy: np.ndarray
    r2: np.ndarray
    good: np.ndarray
    #: per interval, the relative error of r_2 interpolated at its midpoint (a bound of the Newton step's)
    r2_error: np.ndarray
    #: the mode whose width this is (its uncharged width: the lowest root)
    mode: "Uniaxial"
    #: per interval (columns), the cubic's coefficients in its fraction t (the width c0 + t (c1 + t (c2 + t c3)))
    #: and r_2's line (r0 + t r1): one gather of a point's six values
    coefficients: np.ndarray = None
    #: per interval, the cubic in t of the curve's charge factor l1^2 l2^3 W_2 (D^2 = eps times it: s2 = 0), and
    #: the relative error of that cubic at the interval's midpoint times CHARGE_ERROR_SAFETY (inf where the
    #: interval is not regular): :meth:`charge_estimate`
    charge: np.ndarray = None
    charge_error: np.ndarray = None

    def __post_init__(self):
        object.__setattr__(self, "coefficients", np.stack([*_cubic(self.y, self.dy), self.r2[:-1],
                                                           self.r2[1:] - self.r2[:-1]]))

    @classmethod
    def build(cls, mode: "Uniaxial", material, residual, order, exact, k0: int, k1: int) -> "RootTable":
        step = mode.TABLE_STEP
        k = np.arange(k0, k1 + 1)
        x = step * k
        y_all = exact(np.concatenate([x, step * (k[:-1] + 0.5)]))
        y, ym = y_all[: k.size], y_all[k.size:]

        def r(x1, x2):
            return residual(x1, x2, material.planar(x1, x2, order, False))

        start = mode.uncharged_transverse(x)
        yf = np.where(np.isfinite(y), y, start)
        h1, h2 = 1e-6 * x, 1e-6 * yf
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            r1 = (r(x + h1, yf) - r(x - h1, yf)) / (2.0 * h1)
            r2 = (r(x, yf + h2) - r(x, yf - h2)) / (2.0 * h2)
            dy = -r1 / r2
        # a root at the uncharged width itself is regular where the residual vanishes there (the curve starts at
        # that width: an unstretched film's tension), not where it is negative (a slack film, pinned to it)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            starts_there = (y == start) & (r(x, start) == 0.0)
        regular = np.isfinite(y) & ((y > start) | starts_there) & np.isfinite(dy) & (r2 < 0)
        xm = x[:-1] + 0.5 * step
        ymf = np.where(np.isfinite(ym), ym, 1.0)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            r2m = (r(xm, ymf * (1.0 + 1e-6)) - r(xm, ymf * (1.0 - 1e-6))) / (2e-6 * ymf)
        r2 = np.where(regular, r2, -1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            r2_error = np.abs(0.5 * (r2[:-1] + r2[1:]) - r2m) / np.abs(r2m) + 1e-8  # (and r_2's own difference)
        table = cls(k0, k1, step, mode.TABLE_STEP_RTOL, np.where(regular, y, start), np.where(regular, dy, 0.0) * step,
                    r2, np.zeros(k.size - 1, bool), np.where(np.isfinite(r2_error), r2_error, np.inf), mode)
        with np.errstate(invalid="ignore"):
            near = np.abs(table._hermite(xm)[0] - ym) <= mode.TABLE_RTOL * ym
        table.good[:] = regular[:-1] & regular[1:] & np.isfinite(ym) & near
        # the charge factor q = l1^2 l2^3 W_2 along the curve and its slope, q' = 2 l1 l2^3 W_2 + l1^2 (3 l2^2 W_2
        # + l2^3 W_22) l2' + l1^2 l2^3 W_12, at the nodes; its cubic's error at the midpoints, from their exact roots
        yt, dyt = table.y, table.dy / step
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            w = material.planar(x, yt, 2, False, second=("12", "22"))
            q = x * x * yt**3 * w[2]
            dq = (2.0 * x * yt**3 * w[2] + x * x * (3.0 * yt * yt * w[2] + yt**3 * w[5]) * dyt
                  + x * x * yt**3 * w[4]) * step
            charge = np.stack(_cubic(q, dq))
            qm = xm * xm * ymf**3 * material.planar(xm, ymf, 1, False)[2]
            err = np.abs(_horner(charge, 0.5) - qm) / np.abs(qm)
        err = np.where(table.good & np.isfinite(err) & (qm > 0), (err + 1e-12) * cls.CHARGE_ERROR_SAFETY, np.inf)
        object.__setattr__(table, "charge", charge)
        object.__setattr__(table, "charge_error", err)
        return table

    #: how many times the cubic's error at an interval's midpoint (plus 1e-12 for the rounding of its evaluation)
    #: :meth:`charge_estimate` allows anywhere in it (a smooth curve's cubic errs most near the middle: at most
    #: half as much as this allows in the tests)
    CHARGE_ERROR_SAFETY: ClassVar[float] = 16.0

    def charge_estimate(self, l1):
        """(the charge factor l1^2 l2^3 W_2 on the curve at driven stretches l1 from the table's cubic, no polish;
        its relative error bound: inf where the table does not hold the point or its interval is not regular)."""
        l1 = np.asarray(l1, float)
        u = l1 / self.step
        with np.errstate(invalid="ignore"):
            inside = (u >= self.k0) & (u <= self.k1)
        whole = bool(inside.all())
        if not whole:  # (nan or beyond the table: no estimate)
            l1 = np.where(inside, l1, self.k0 * self.step)
        j, t = self._interval(l1)
        est = _gathered_horner(self.charge, j, t)
        err = np.take(self.charge_error, j)
        if not whole:
            est[~inside], err[~inside] = np.nan, np.inf
        return est, err

    def _interval(self, p):
        """(the interval, the fraction of it) of stretches p the table holds."""
        # (written out: the grid is uniform, and scipy.interpolate would cost its import, about 1 s); from p
        # alone, the same in every table holding it
        u = p / self.step
        node = np.floor(u)
        np.maximum(node, self.k0, out=node)  # (np.clip's own checks cost as much again)
        np.minimum(node, self.k1 - 1, out=node)
        j = node.astype(np.intp)
        j -= self.k0
        np.subtract(u, node, out=u)
        return j, u

    def _hermite(self, p):
        """(the interpolant's width, the interval, r_2 interpolated) at stretches p."""
        j, t = self._interval(p)
        c = self.coefficients
        slope = np.take(c[5], j)
        slope *= t
        slope += np.take(c[4], j)
        return _gathered_horner(c, j, t), j, slope

    def roots(self, material, l1, residual, order, exact):
        """The first roots at driven stretches l1, and W_2 at them where the table gave them (nan where the exact
        search did) [-, Pa]: the polish evaluates the material to second order, so W_2 at the polished root is its
        value at the point polished plus W_22 times the step (the step's square, below 1e-18 of the width,
        is beyond rounding)."""
        q = l1.ravel()
        with np.errstate(invalid="ignore"):
            inside = (q >= self.k0 * self.step) & (q <= self.k1 * self.step)
        at = None if inside.all() else np.flatnonzero(inside)  # (None: every point, none gathered)
        p = q if at is None else q[at]
        z0, j, slope = self._hermite(p)
        keep = self.good[j]
        if not keep.all():
            at = np.flatnonzero(keep) if at is None else at[keep]
            p, z0, j, slope = p[keep], z0[keep], j[keep], slope[keep]
        out = w2_out = None
        first = True
        for _ in range(2):  # (a second step where the first one's error, its size times r_2's, is above rounding)
            if not p.size:
                break
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                # (W_22 for W_2 at the root; a first-order residual reads no other second derivative)
                w = material.planar(p, z0, 2, False, second=SECOND if order >= 2 else ("22",))
                step = residual(p, z0, w) / slope
                w2 = w[2] - w[5] * step
            z0 = z0 - step
            small = np.abs(step) <= self.step_rtol * z0 if first else np.isfinite(step)
            small &= z0 >= self.mode.uncharged_transverse(p)  # (the root search never answers below the uncharged width)
            done = small & (np.abs(step) * self.r2_error[j] <= 4e-16 * z0)
            if done.all():
                if at is None:  # (every point settled at once: the polished widths are the roots)
                    out, w2_out = z0, w2
                else:
                    out, w2_out = _scatter(out, at, z0, q.shape), _scatter(w2_out, at, w2, q.shape)
                break
            settled = at[done] if at is not None else np.flatnonzero(done)
            out, w2_out = _scatter(out, settled, z0[done], q.shape), _scatter(w2_out, settled, w2[done], q.shape)
            again = small & ~done
            at = at[again] if at is not None else np.flatnonzero(again)
            p, z0, j, slope, first = p[again], z0[again], j[again], slope[again], False
        if out is None:
            out, w2_out = np.full(q.shape, np.nan), np.full(q.shape, np.nan)
        rest = np.flatnonzero(np.isnan(out))
        if rest.size:
            out[rest] = exact(q[rest])
        return out.reshape(l1.shape), w2_out.reshape(l1.shape)


def _scatter(into, at, values, shape):
    """``into`` (nan where it is None, of ``shape``) with ``values`` at the flat indices ``at``."""
    if into is None:
        into = np.full(shape, np.nan)
    into[at] = values
    return into


def _cubic(v, dv):
    """Per interval of uniform nodes, the coefficients (c0, c1, c2, c3) in its fraction t of the cubic Hermite
    interpolant of values v with slopes dv (per interval) at the nodes."""
    v0, v1, d0, d1 = v[:-1], v[1:], dv[:-1], dv[1:]
    return v0, d0, 3.0 * (v1 - v0) - 2.0 * d0 - d1, 2.0 * (v0 - v1) + d0 + d1


def _horner(c, t):
    """c0 + t (c1 + t (c2 + t c3)): a cubic of :func:`_cubic` at fractions t."""
    return c[0] + t * (c[1] + t * (c[2] + t * c[3]))


def _gathered_horner(c, j, t):
    """:func:`_horner` of the cubics of intervals j (the columns of c) at fractions t, each coefficient gathered as
    it is added (the same operations in the same order: one array and one gather at a time, not all four)."""
    z = np.take(c[3], j)
    for k in (2, 1, 0):
        z *= t
        z += np.take(c[k], j)
    return z


def _node_slopes(y):
    """dy/du at uniform nodes u = 0, 1, .., K (axis 0), to fourth order (central inside, one-sided at the ends)."""
    d = np.empty_like(y)
    d[2:-2] = (y[:-4] - 8.0 * y[1:-3] + 8.0 * y[3:-1] - y[4:]) / 12.0
    d[0] = (-25.0 * y[0] + 48.0 * y[1] - 36.0 * y[2] + 16.0 * y[3] - 3.0 * y[4]) / 12.0
    d[1] = (-3.0 * y[0] - 10.0 * y[1] + 18.0 * y[2] - 6.0 * y[3] + y[4]) / 12.0
    d[-2] = (3.0 * y[-1] + 10.0 * y[-2] - 18.0 * y[-3] + 6.0 * y[-4] - y[-5]) / 12.0
    d[-1] = (25.0 * y[-1] - 48.0 * y[-2] + 36.0 * y[-3] - 16.0 * y[-4] + 3.0 * y[-5]) / 12.0
    return d


@dataclass(frozen=True)
class Traced(Loading):
    """lambda2 given as a function of lambda1, per design: the width a free strip traces along the legs of a
    cycle in time (``cycles.in_time`` relaxes it until s2 = 0 at every step). A piece k holds lambda2 at
    ``nodes + 1`` stretches spread evenly from ``lo[k]`` to ``hi[k]`` (arrays (nodes + 1, n), (n,), (n,));
    between them a cubic Hermite interpolant with fourth-order slopes, beyond the pieces a straight line.
    A stretch reads the piece whose range holds it (the last whose ``lo`` it reaches): pieces meet at their
    ends, where the slope may jump (an event of the cycle)."""

    lo: tuple = ()
    hi: tuple = ()
    values: tuple = ()

    name: ClassVar[str] = "traced"
    label: ClassVar[str] = "uniaxial"
    fit_case: ClassVar[str] = "uniaxial"
    free_in_stability: ClassVar[bool] = True

    def _piece(self, k, l1):
        """(l2, dl2/dl1, d2l2/dl1^2) of piece k at l1 (..., n)."""
        y = self.values[k]
        K = y.shape[0] - 1
        lo, hi = self.lo[k], self.hi[k]
        span = np.where(hi > lo, hi - lo, 1.0)
        u = (l1 - lo) / span * K
        i = np.clip(np.floor(u), 0, K - 1).astype(int)
        s = u - i
        ends = self.__dict__.get(("_ends", k))  # each interval's (y0, y1, y0', y1') (K, n, 4), made once
        if ends is None:
            dy = _node_slopes(y)
            ends = self.__dict__.setdefault(("_ends", k), np.stack([y[:-1], y[1:], dy[:-1], dy[1:]], axis=-1))
        n = y.shape[1]
        flat = i.reshape(-1, n) if i.ndim > 1 else i[None]
        got = ends[flat, np.arange(n)]  # (one gather of all four)
        y0, y1, d0, d1 = (got[..., j].reshape(i.shape) for j in range(4))
        inside = (s >= 0.0) & (s <= 1.0)
        sc = np.clip(s, 0.0, 1.0)
        h00, h10, h01, h11 = (2 * sc**3 - 3 * sc**2 + 1, sc**3 - 2 * sc**2 + sc, -2 * sc**3 + 3 * sc**2,
                              sc**3 - sc**2)
        v = h00 * y0 + h10 * d0 + h01 * y1 + h11 * d1
        dv = (6 * sc**2 - 6 * sc) * (y0 - y1) + (3 * sc**2 - 4 * sc + 1) * d0 + (3 * sc**2 - 2 * sc) * d1
        ddv = (12 * sc - 6) * (y0 - y1) + (6 * sc - 4) * d0 + (6 * sc - 2) * d1
        # beyond the nodes: the line of the end's slope
        end = np.where(s < 0.0, 0.0, 1.0)
        v = np.where(inside, v, v + dv * (s - end))
        ddv = np.where(inside, ddv, 0.0)
        per = K / span
        return v, dv * per, ddv * per * per

    def transverse(self, l1):
        l1 = _a(l1)
        out = self._piece(0, l1)
        for k in range(1, len(self.values)):
            use = l1 >= np.minimum(self.lo[k], self.hi[k])
            out = tuple(np.where(use, b, a) for a, b in zip(out, self._piece(k, l1)))
        return out

    def take(self, idx) -> "Traced":
        return Traced(tuple(x[idx] for x in self.lo), tuple(x[idx] for x in self.hi),
                      tuple(y[:, idx] for y in self.values))

    @classmethod
    def of(cls, pieces) -> "Traced":
        """From pieces (stretches (nodes + 1, n) evenly spread, lambda2 there (nodes + 1, n)), the pieces in
        ascending order of stretch (each piece's stretches ascending or descending)."""
        lo, hi, values = [], [], []
        for x, y in pieces:
            x, y = _a(x), _a(y)
            if np.all(x[-1] >= x[0]):
                lo.append(x[0]), hi.append(x[-1]), values.append(y)
            else:
                lo.append(x[-1]), hi.append(x[0]), values.append(y[::-1])
        return cls(tuple(lo), tuple(hi), tuple(values))


#: the limit curves' tables this process keeps (:meth:`Uniaxial.tabulated_first_root`)
_TABLES = Kept(64)


#: Registered loading modes by name.
LOADINGS: dict[str, type[Loading]] = {}


def register_loading(cls: type[Loading]) -> type[Loading]:
    """Register a loading mode (usable as a class decorator)."""
    LOADINGS[cls.name] = cls
    return cls


def unregister_loading(name: str) -> None:
    LOADINGS.pop(name, None)


register_loading(Equibiaxial)
register_loading(PureShear)
register_loading(Uniaxial)

EQUIBIAXIAL = Equibiaxial()


def loading(name: str = "equibiaxial", transverse_stretch=None) -> Loading:
    """The mode of a name, with its design value (pure shear: the transverse stretch, default 1)."""
    return LOADINGS[name].build(transverse_stretch)

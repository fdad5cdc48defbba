"""Hyperelastic material models of an incompressible film, for the three homogeneous load cases
that a laboratory uses:

=============  =====================================  =====================
load case      principal stretches                    nominal stress
=============  =====================================  =====================
``uniaxial``   lam, lam^-1/2, lam^-1/2                P = dW/dlam
``planar``     lam, 1, lam^-1 (pure shear)            P = dW/dlam
``biaxial``    lam, lam, lam^-2 (the DEG cycle's)     s = (1/2) dW/dlam (each direction)
=============  =====================================  =====================

Every model is one strain-energy function ``W`` [J/m^3]; its stresses [Pa] and the
stretch derivative of the stress (for the electromechanical-instability criterion)
follow from it for every load case. Invariant-based models (neo-Hookean,
Mooney-Rivlin, Yeoh, Gent) are given as ``W(I1, I2)`` with its first and second
derivatives; the Ogden model is given in principal stretches.

Parameters broadcast against ``lam``. Multi-term parameters (Ogden ``mu_k``,
``alpha_k``) carry the term index on their *last* axis, so a batch of designs has
shape ``(n, K)`` while ``lam`` has shape ``(..., n)``.

Adding a model is one function and one :func:`register_model` call: its parameters are
declared once, in its :class:`HyperelasticModel` entry (name, dimension, per-term or scalar,
constraint, fit starts and bounds), and the config schema, sweeps, the CLI's model choices,
``deg fit`` and the TOML writer all read them from :data:`MODELS`.
"""

from __future__ import annotations

import functools
import inspect
import itertools
import math
from dataclasses import dataclass, field
from typing import Callable, Iterable

import numpy as np

from .arrays import sum_last

LOAD_CASES = ("uniaxial", "planar", "biaxial")
#: in-plane directions that share the work of the load case (2 for equal-biaxial)
_DIRECTIONS = {"uniaxial": 1.0, "planar": 1.0, "biaxial": 2.0}


def _check_case(case):
    if case not in _DIRECTIONS:
        raise ValueError(f"unknown load case {case!r}; expected one of {', '.join(LOAD_CASES)}")


# --- kinematics of the load cases ---------------------------------------------------------


def invariants(lam, case="biaxial"):
    """I1, I2 and their first and second stretch derivatives along a load case [-].

    Returns (I1, I2, dI1, dI2, d2I1, d2I2).
    """
    _check_case(case)
    lam = np.asarray(lam, dtype=float)
    if case == "uniaxial":  # lam, lam^-1/2, lam^-1/2
        return (lam**2 + 2.0 / lam, 2.0 * lam + lam**-2, 2.0 * lam - 2.0 * lam**-2, 2.0 - 2.0 * lam**-3,
                2.0 + 4.0 * lam**-3, 6.0 * lam**-4)
    if case == "planar":  # lam, 1, 1/lam: I1 = I2
        i1 = lam**2 + 1.0 + lam**-2
        d1 = 2.0 * lam - 2.0 * lam**-3
        dd1 = 2.0 + 6.0 * lam**-4
        return i1, i1, d1, d1, dd1, dd1
    # biaxial: lam, lam, lam^-2
    return (2.0 * lam**2 + lam**-4, lam**4 + 2.0 * lam**-2, 4.0 * lam - 4.0 * lam**-5, 4.0 * lam**3 - 4.0 * lam**-3,
            4.0 + 20.0 * lam**-6, 12.0 * lam**2 + 12.0 * lam**-4)


def planar_invariants(l1, l2):
    """I1, I2 of the stretches (l1, l2, 1/(l1 l2)) and their partial derivatives in l1 and l2 [-].

    Returns ((I1, I1_1, I1_2, I1_11, I1_12, I1_22), (I2, I2_1, I2_2, I2_11, I2_12, I2_22)).
    """
    l1, l2 = np.asarray(l1, dtype=float), np.asarray(l2, dtype=float)
    a1, a2 = 1.0 / (l1 * l1), 1.0 / (l2 * l2)  # l1^-2, l2^-2
    q = a1 * a2  # lambda3^2
    i1 = (l1 * l1 + l2 * l2 + q, 2.0 * l1 - 2.0 * q / l1, 2.0 * l2 - 2.0 * q / l2,
          2.0 + 6.0 * q * a1, 4.0 * q / (l1 * l2), 2.0 + 6.0 * q * a2)
    p = l1 * l1 * l2 * l2  # lambda3^-2
    i2 = (a1 + a2 + p, -2.0 * a1 / l1 + 2.0 * p / l1, -2.0 * a2 / l2 + 2.0 * p / l2,
          6.0 * a1 * a1 + 2.0 * l2 * l2, 4.0 * l1 * l2, 6.0 * a2 * a2 + 2.0 * l1 * l1)
    return i1, i2


#: the second derivatives of W(l1, l2) a planar evaluation of order 2 gives unless told fewer: W_11, W_12, W_22
SECOND = ("11", "12", "22")


# --- invariant-based strain energies: W(I1, I2) and its derivatives -----------------------------
# Each returns (W, W_1, W_2, W_11, W_12, W_22), derivatives with respect to I1 and I2 [Pa].


def neo_hookean(I1, I2, mu):
    """neo-Hookean: ``W = mu/2 (I1 - 3)``; mu [Pa] is the shear modulus."""
    zero = 0.0 * I1
    return 0.5 * mu * (I1 - 3.0), 0.5 * mu + zero, zero, zero, zero, zero


def mooney_rivlin(I1, I2, C10, C01):
    """Mooney-Rivlin: ``W = C10 (I1 - 3) + C01 (I2 - 3)``; C10, C01 [Pa]; shear modulus 2 (C10 + C01)."""
    zero = 0.0 * I1
    return C10 * (I1 - 3.0) + C01 * (I2 - 3.0), C10 + zero, C01 + zero, zero, zero, zero


def yeoh(I1, I2, C1, C2, C3):
    """Yeoh: ``W = C1 (I1 - 3) + C2 (I1 - 3)^2 + C3 (I1 - 3)^3``; C1, C2, C3 [Pa]; shear modulus 2 C1."""
    x = I1 - 3.0
    zero = 0.0 * I1
    return (C1 * x + C2 * x**2 + C3 * x**3, C1 + 2.0 * C2 * x + 3.0 * C3 * x**2, zero,
            2.0 * C2 + 6.0 * C3 * x, zero, zero)


def gent(I1, I2, mu, Jlim):
    """Gent: ``W = -(mu Jlim / 2) ln(1 - (I1 - 3) / Jlim)``; mu [Pa], Jlim [-]; shear modulus mu.

    Defined while ``I1 - 3 < Jlim`` (the chains' locking stretch).
    """
    x = (I1 - 3.0) / Jlim
    g = 1.0 - x
    zero = 0.0 * I1
    # log1p keeps the energy exact for a large Jlim, where it tends to neo-Hookean mu/2 (I1 - 3)
    return -0.5 * mu * Jlim * np.log1p(-x), 0.5 * mu / g, zero, 0.5 * mu / (Jlim * g**2), zero, zero


#: the five-term series of the inverse Langevin function in the eight-chain model (Arruda & Boyce 1993)
_AB_C = (1.0 / 2.0, 1.0 / 20.0, 11.0 / 1050.0, 19.0 / 7000.0, 519.0 / 673750.0)


def arruda_boyce(I1, I2, mu, lambda_lock):
    """Arruda-Boyce eight-chain model (five-term series, as in Abaqus):
    ``W = mu sum_i C_i / lambda_lock^(2i-2) (I1^i - 3^i)``, C = 1/2, 1/20, 11/1050, 19/7000, 519/673750;
    mu [Pa], lambda_lock [-] the chain locking stretch (N = lambda_lock^2 segments). Shear modulus
    ``mu (1 + 3/(5 L^2) + 99/(175 L^4) + 513/(875 L^6) + 42039/(67375 L^8))``, L = lambda_lock.

    E. M. Arruda, M. C. Boyce, J. Mech. Phys. Solids 41 (1993) 389-412.
    """
    beta = 1.0 / np.asarray(lambda_lock, float) ** 2
    k = [c * beta ** (i - 1) for i, c in enumerate(_AB_C, start=1)]  # W / mu = sum_i k_i (I1^i - 3^i)
    p, p3, w1, w11 = k[4], k[4], 5.0 * k[4], 20.0 * k[4]  # Horner: P(x) = sum_i k_i x^i, P', P''
    for i in (4, 3, 2, 1):
        p, p3, w1 = p * I1 + k[i - 1], p3 * 3.0 + k[i - 1], w1 * I1 + i * k[i - 1]
        if i > 1:
            w11 = w11 * I1 + i * (i - 1) * k[i - 1]
    zero = 0.0 * I1
    return mu * (p * I1 - p3 * 3.0), mu * w1, zero, mu * w11, zero, zero


def _arruda_boyce_shear_modulus(mu, lambda_lock):
    b = 1.0 / np.asarray(lambda_lock, float) ** 2
    return np.asarray(mu, float) * (1.0 + 3.0 / 5.0 * b + 99.0 / 175.0 * b**2 + 513.0 / 875.0 * b**3
                                    + 42039.0 / 67375.0 * b**4)


def _invariant_model(W):
    """Energy, stress and stress derivative along the load cases from W(I1, I2)."""

    def energy(lam, case="biaxial", **p):
        i1, i2, *_ = invariants(lam, case)
        return W(i1, i2, **p)[0]

    def stress(lam, case="biaxial", **p):
        i1, i2, d1, d2, _, _ = invariants(lam, case)
        _, w1, w2, *_ = W(i1, i2, **p)
        return (w1 * d1 + w2 * d2) / _DIRECTIONS[case]

    def stress_derivative(lam, case="biaxial", **p):
        i1, i2, d1, d2, dd1, dd2 = invariants(lam, case)
        _, w1, w2, w11, w12, w22 = W(i1, i2, **p)
        return (w11 * d1**2 + 2.0 * w12 * d1 * d2 + w22 * d2**2 + w1 * dd1 + w2 * dd2) / _DIRECTIONS[case]

    return energy, stress, stress_derivative


def _invariant_planar(W):
    """W(l1, l2) and its partial derivatives (W, W_1, W_2, W_11, W_12, W_22) [J/m^3, Pa] from W(I1, I2)."""

    def planar(l1, l2, order=2, energy=True, second=SECOND, **p):
        (i1, i1_1, i1_2, i1_11, i1_12, i1_22), (i2, i2_1, i2_2, i2_11, i2_12, i2_22) = planar_invariants(l1, l2)
        w, w1, w2, w11, w12, w22 = W(i1, i2, **p)
        if order == 0:
            return (w,)
        if order == 1:
            return w, w1 * i1_1 + w2 * i2_1, w1 * i1_2 + w2 * i2_2
        return (w, w1 * i1_1 + w2 * i2_1, w1 * i1_2 + w2 * i2_2,
                w11 * i1_1**2 + 2.0 * w12 * i1_1 * i2_1 + w22 * i2_1**2 + w1 * i1_11 + w2 * i2_11,
                w11 * i1_1 * i1_2 + w12 * (i1_1 * i2_2 + i1_2 * i2_1) + w22 * i2_1 * i2_2 + w1 * i1_12 + w2 * i2_12,
                (w11 * i1_2**2 + 2.0 * w12 * i1_2 * i2_2 + w22 * i2_2**2 + w1 * i1_22 + w2 * i2_22
                 if "22" in second else None))

    return planar


# --- Ogden, N terms (the seed's convention), in principal stretches ---------------------------------

#: exponents e_i of the principal stretches lam^e_i of each load case
_EXPONENTS = {"uniaxial": (1.0, -0.5, -0.5), "planar": (1.0, 0.0, -1.0), "biaxial": (1.0, 1.0, -2.0)}


def _stretch_power(lam, alpha):
    """lam^alpha for stretches lam > 0, as exp(alpha ln lam): numpy's pow costs about 1.5 times exp and log
    together (the two agree to about |alpha ln lam| ulp, far below what any result of the cycle resolves)."""
    t = np.log(lam)
    t = np.multiply(alpha, t, out=t if _fits(alpha, t.shape) and t.dtype == float else None)
    return np.exp(t, out=t)


def _terms(lam, *params):
    """Broadcast ``lam`` against term-indexed parameters (term axis last)."""
    lam = np.asarray(lam, dtype=float)[..., None]
    return (lam, *(np.asarray(p, dtype=float) for p in params))


def _sum_terms(x):
    """Sum over the term axis (last); a single term needs no reduction."""
    return x[..., 0] if x.shape[-1] == 1 else sum_last(x)


def _powers(p, case):
    """lam^(e_i alpha) for the principal stretches of a case, from p = lam^alpha (one power only)."""
    if case == "biaxial":
        q = 1.0 / (p * p)
        return ((1.0, p), (1.0, p), (-2.0, q))
    if case == "uniaxial":
        q = 1.0 / np.sqrt(p)
        return ((1.0, p), (-0.5, q), (-0.5, q))
    return ((1.0, p), (0.0, 1.0 + 0.0 * p), (-1.0, 1.0 / p))


def _weighted(powers):
    """``sum(e * x for e, x in powers)``, bit for bit (the powers are positive: no start at 0 is needed, and a weight
    of 1 multiplies nothing)."""
    total = None
    for e, x in powers:
        term = x if e == 1.0 else e * x
        total = term if total is None else total + term
    return total


def ogden_energy(lam, mu, alpha, case="biaxial"):
    """Ogden strain energy [J/m^3]: ``W = sum_k mu_k/alpha_k (lam1^alpha_k + lam2^alpha_k + lam3^alpha_k - 3)``.

    mu [Pa] and alpha [-] are sequences of equal length (term axis last). With this (the seed's)
    convention the small-strain shear modulus is ``sum_k mu_k alpha_k / 2``.
    Equal-biaxial: ``sum mu_k/alpha_k (2 lam^alpha_k + lam^(-2 alpha_k) - 3)``.
    """
    _check_case(case)
    lam, mu, alpha = _terms(lam, mu, alpha)
    powers = _powers(_stretch_power(lam, alpha), case)
    return _sum_terms(mu / alpha * (sum(x for _, x in powers) - 3.0))


def ogden_stress(lam, mu, alpha, case="biaxial"):
    """Ogden nominal stress of a load case [Pa].

    ``P = sum_k mu_k sum_i e_i lam^(e_i alpha_k - 1) / m`` (m = 2 directions for equal-biaxial);
    equal-biaxial: ``s = sum mu_k (lam^(alpha_k - 1) - lam^(-2 alpha_k - 1))``.
    """
    _check_case(case)
    lam, mu, alpha = _terms(lam, mu, alpha)
    powers = _powers(_stretch_power(lam, alpha), case)
    return _sum_terms(mu * _weighted(powers) / lam) / _DIRECTIONS[case]


def ogden_stress_derivative(lam, mu, alpha, case="biaxial"):
    """d P / d lam of the Ogden model along a load case [Pa]:
    ``sum_k mu_k sum_i e_i (e_i alpha_k - 1) lam^(e_i alpha_k - 2) / m``."""
    _check_case(case)
    lam, mu, alpha = _terms(lam, mu, alpha)
    powers = _powers(_stretch_power(lam, alpha), case)
    return _sum_terms(mu * sum(e * (e * alpha - 1.0) * x for e, x in powers) / (lam * lam)) / _DIRECTIONS[case]


def ogden_stress_gradient(lam, mu, alpha, case="biaxial"):
    """d P / d mu_k and d P / d alpha_k of the Ogden stress of a load case, per term (term axis last) [Pa, Pa]:
    ``dP/dmu_k = sum_i e_i lam^(e_i alpha_k - 1) / m``, ``dP/dalpha_k = mu_k sum_i e_i^2 ln(lam)
    lam^(e_i alpha_k - 1) / m``."""
    _check_case(case)
    lam, mu, alpha = _terms(lam, mu, alpha)
    powers = _powers(_stretch_power(lam, alpha), case)
    m = _DIRECTIONS[case]
    d_mu = _weighted(powers) / lam / m
    d_alpha = mu * np.log(lam) * sum(e * e * x for e, x in powers) / lam / m
    return {"mu": d_mu, "alpha": d_alpha}


def ogden_planar(l1, l2, mu, alpha, order=2, energy=True, second=SECOND):
    """Ogden W(l1, l2) (lambda3 = 1/(l1 l2)) and its partial derivatives (W, W_1, W_2, W_11, W_12, W_22)
    up to ``order`` (0: W alone, 1: W and the stresses): ``W_1 = sum mu_k (l1^a - l3^a) / l1``,
    ``W_11 = sum mu_k ((a - 1) l1^a + (a + 1) l3^a) / l1^2``, ``W_12 = sum mu_k a l3^a / (l1 l2)`` (a = alpha_k).
    l2 may be one value per design (a clamped strip): its powers are then computed once. Without ``energy``
    W itself is None (the stresses alone are asked for); ``second``: the second derivatives to compute (the others
    None)."""
    l1, mu, alpha = _terms(l1, mu, alpha)
    l2 = np.asarray(l2, dtype=float)[..., None]
    p1, p2 = _stretch_power(l1, alpha), _stretch_power(l2, alpha)
    p3 = p1 * p2
    np.divide(1.0, p3, out=p3)
    w = _sum_terms(mu / alpha * (p1 + p2 + p3 - 3.0)) if energy or order == 0 else None
    if order == 0:
        return (w,)
    # the same operations as mu (x - y) / z, in place (a sweep's grids are large: fewer temporaries)
    out = (w, _sum_terms(_scaled(mu, p1 - p3, l1)), _sum_terms(_scaled(mu, p2 - p3, l2)))
    if order == 1:
        return out
    w11 = _sum_terms(_scaled(mu, (alpha - 1.0) * p1 + (alpha + 1.0) * p3, l1 * l1)) if "11" in second else None
    w22 = _sum_terms(_scaled(mu, (alpha - 1.0) * p2 + (alpha + 1.0) * p3, l2 * l2)) if "22" in second else None
    w12 = _sum_terms(_scaled(mu * alpha, p3, l1 * l2)) if "12" in second else None  # (p3's last use: into its memory)
    return out + (w11, w12, w22)


def _fits(a, shape) -> bool:
    """Whether a broadcasts into ``shape`` without enlarging it (each of its axes, from the last, 1 or shape's)."""
    s = np.shape(a)
    return len(s) <= len(shape) and all(x == 1 or x == y for x, y in zip(reversed(s), reversed(shape)))


def _scaled(scale, x, over):
    """scale * x / over, rounded as written, into x's memory where the shapes allow."""
    t = np.multiply(scale, x, out=x if _fits(scale, x.shape) else None)
    return np.divide(t, over, out=t if _fits(over, t.shape) else None)


def ogden_shear_modulus(mu, alpha):
    """Small-strain shear modulus of the seed's Ogden convention, ``sum mu_k alpha_k / 2`` [Pa]."""
    return np.sum(np.asarray(mu, float) * np.asarray(alpha, float), axis=-1) / 2.0


def gent_locking_stretch(Jlim, case="biaxial"):
    """Stretch at which the Gent energy diverges along a load case [-]: I1(lam) - 3 = Jlim."""
    Jlim = np.asarray(Jlim, dtype=float)
    lam = np.sqrt(Jlim + 3.0) + 1.0  # above the root; I1 is convex and increasing for lam >= 1
    for _ in range(80):
        i1, _, d1, *_ = invariants(lam, case)
        lam = lam - (i1 - 3.0 - Jlim) / d1
    return lam


# --- registry ------------------------------------------------------------------------------------

POSITIVE = "positive"  #: the value must be > 0


@dataclass(frozen=True)
class Parameter:
    """One parameter of a model, declared once.

    name: its key in a config (``material.<name>``) and in the model function's signature;
    dimension: a dimension name of :data:`degcli.units.SI_UNITS` (``"pressure"``, ``"dimensionless"``);
    per_term: given as a list, one value per term (Ogden's ``mu_k``, ``alpha_k``);
    constraint: :data:`POSITIVE` or None (any finite value; a model-level check may add more);
    fit_starts: starting values of ``deg fit``, in units of ``fit_scale``;
    fit_bounds: (low, high) bounds of ``deg fit``, in units of ``fit_scale``;
    fit_scale: ``"modulus"`` (the data's small-strain shear modulus), ``"one"``, or ``"locking"``
    (``I1 - 3`` at the data's largest stretch, for Gent's ``Jlim``).
    """

    name: str
    dimension: str = "pressure"
    per_term: bool = False
    constraint: str | None = POSITIVE
    fit_starts: tuple[float, ...] = (1.0,)
    fit_bounds: tuple[float, float] = (0.0, math.inf)
    fit_scale: str = "modulus"
    description: str = ""
    #: the magnitudes a config may give it [SI] (None: its dimension's, ``units.VALID_MAGNITUDES``)
    valid: tuple[float, float] | None = None


@dataclass(frozen=True)
class FitContext:
    """What a model's fit starts and bounds are scaled by: the data's small-strain shear modulus G0 [Pa],
    the number of terms, the load case and the largest stretch of the data; and the data itself, for
    models whose starts are computed from it: ``data`` is a tuple of (case, stretch, stress [Pa],
    residual weights) per load case."""

    G0: float
    terms: int
    case: str
    lam_max: float
    data: tuple = ()
    #: the parameters of the fit with one term less, when there is one: a start of this fit
    previous: dict | None = None

    def scale(self, kind: str) -> float:
        if kind == "modulus":
            return self.G0
        if kind == "locking":
            return float(invariants(self.lam_max, self.case)[0]) - 3.0
        return 1.0


@dataclass(frozen=True)
class FitStart:
    """One start of a least-squares fit: parameter values and bounds, by name (lists for term parameters)."""

    values: dict
    lower: dict
    upper: dict


@dataclass(frozen=True)
class HyperelasticModel:
    """A registered model: its functions, its parameters and how to check and fit them.

    energy, stress, stress_derivative: ``f(lam, case="biaxial", **params)`` [J/m^3, Pa, Pa];
    planar: ``f(l1, l2, order=2, energy=True, second=SECOND, **params) -> (W, W_1, W_2, W_11, W_12, W_22)``,
    the energy of any planar stretch (l1, l2, 1/(l1 l2)) and its partial derivatives up to ``order`` [J/m^3, Pa]
    (``core.kinematics``; W may be None without ``energy``, a second derivative not in ``second``);
    shear_modulus: ``f(**params)`` [Pa]; check: ``f(**params) -> message or None`` for constraints
    that couple parameters (the message starts with the key it names); max_stretch:
    ``f(case, **params)``, the largest stretch where the model is defined (none: unbounded);
    fit_starts: ``f(FitContext) -> iterable of FitStart``, when the per-parameter starts do not suffice.
    stress_gradient: ``f(lam, case, **params) -> {name: d stress / d parameter}`` (term axis last), the
    fit's Jacobian in closed form (optional: finite differences stand in).
    """

    name: str
    energy: Callable
    stress: Callable
    stress_derivative: Callable
    shear_modulus: Callable
    parameters: tuple[Parameter, ...]
    description: str = ""
    check: Callable | None = None
    max_stretch: Callable | None = None
    fit_starts: Callable | None = None
    planar: Callable | None = None
    stress_gradient: Callable | None = None

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def has_terms(self) -> bool:
        return any(p.per_term for p in self.parameters)

    def parameter(self, name: str) -> Parameter:
        return next(p for p in self.parameters if p.name == name)

    def starts(self, ctx: FitContext) -> Iterable[FitStart]:
        """Starting points and bounds of a fit: the model's own, or every combination of the
        per-parameter starts (term parameters: the same start for every term)."""
        if self.fit_starts is not None:
            yield from self.fit_starts(ctx)
            return

        def shaped(p, v):
            return [v] * ctx.terms if p.per_term else v

        lower = {p.name: shaped(p, p.fit_bounds[0] * ctx.scale(p.fit_scale)) for p in self.parameters}
        upper = {p.name: shaped(p, p.fit_bounds[1] * ctx.scale(p.fit_scale)) for p in self.parameters}
        for combo in itertools.product(*(p.fit_starts for p in self.parameters)):
            values = {p.name: shaped(p, v * ctx.scale(p.fit_scale)) for p, v in zip(self.parameters, combo)}
            yield FitStart(values, lower, upper)

    def validate(self, params: dict) -> str | None:
        """The first problem of a parameter set (a message starting with the key), or None."""
        for p in self.parameters:
            values = np.ravel(np.asarray(params[p.name], float))
            for k, v in enumerate(values):
                key = f"{p.name}.{k}" if p.per_term else p.name
                if not math.isfinite(v):
                    return f"{key}: must be a finite number, got {v:g}"
                if p.constraint == POSITIVE and not v > 0:
                    return f"{key}: must be positive, got {v:g}"
        return self.check(**params) if self.check is not None else None


#: The registered models by name.
MODELS: dict[str, HyperelasticModel] = {}


def register_model(model: HyperelasticModel) -> HyperelasticModel:
    """Add (or replace) a model in the registry; returns it."""
    MODELS[model.name] = model
    return model


def unregister_model(name: str) -> None:
    MODELS.pop(name, None)


def invariant_model(name, W, parameters, shear_modulus, description="", **kw) -> HyperelasticModel:
    """A model from ``W(I1, I2, **params) -> (W, W_1, W_2, W_11, W_12, W_22)``: energy, stress and
    stress derivative of every load case follow."""
    e, s, ds = _invariant_model(W)
    return HyperelasticModel(name, e, s, ds, shear_modulus, tuple(parameters), description,
                             planar=_invariant_planar(W), **kw)


def _ogden_check(mu, alpha):
    mu, alpha = np.ravel(np.asarray(mu, float)), np.ravel(np.asarray(alpha, float))
    if len(mu) != len(alpha) or not len(mu):
        return f"mu/alpha: lists of unequal length ({len(mu)} and {len(alpha)})"
    for k, (m, a) in enumerate(zip(mu, alpha)):
        if a == 0 or m * a <= 0:
            return f"mu.{k}/alpha.{k}: each Ogden term needs mu*alpha > 0 (got mu={m:g} Pa, alpha={a:g})"
    return None


#: exponents tried as starts of an Ogden fit without data
_OGDEN_START_ALPHAS = (0.5, 1.0, 2.0, 3.0, 5.0, 8.0)
#: the exponent grid of the variable-projection starts: magnitudes log-spaced over the fit's bounds [0.02, 40],
#: and the round ones published fits use (a material whose exponents are round is then started on them), both
#: signs (a term may soften or stiffen either way)
_OGDEN_ALPHA_MAGNITUDES = np.unique(np.round(np.concatenate([
    np.geomspace(0.02, 40.0, 18), [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 20.0]]), 12))
_OGDEN_ALPHA_GRID = tuple(np.concatenate([-_OGDEN_ALPHA_MAGNITUDES[::-1], _OGDEN_ALPHA_MAGNITUDES]))
#: starts kept from the grid (the best by residual, each refined in every parameter)
_OGDEN_STARTS_KEPT = 12
#: the most exponent combinations scored at once (more terms: a coarser grid)
_OGDEN_COMBOS_MAX = 40000


def nonnegative_fits_of_every_combination(columns, target, k: int):
    """For every combination of ``k`` distinct columns of ``columns`` (m x g), the non-negative least-squares
    fit of ``target`` (m,) by them, all at once: returns (combinations (C, k) column indices, coefficients
    (C, k) >= 0, residual sums of squares (C,)).

    The non-negative optimum is the unconstrained least-squares fit on one subset of the columns (its
    positive coefficients) with all its coefficients positive, and every such subset fit is a feasible
    point: so the optimum is the best of the subset fits that are feasible, each a small batched solve of
    the normal equations (the Gram matrix is formed once)."""
    gram, rhs = columns.T @ columns, columns.T @ target
    total = float(target @ target)
    combos = np.array(list(itertools.combinations(range(columns.shape[1]), k)), dtype=np.intp).reshape(-1, k)
    best_rss = np.full(len(combos), total)  # the empty subset: every coefficient zero
    best_x = np.zeros((len(combos), k))
    ridge = 1e-13 * np.trace(gram) / max(gram.shape[0], 1)
    for size in range(1, k + 1):
        for subset in itertools.combinations(range(k), size):
            idx = combos[:, subset]
            g = gram[idx[:, :, None], idx[:, None, :]] + ridge * np.eye(size)
            b = rhs[idx]
            with np.errstate(all="ignore"):
                try:
                    x = np.linalg.solve(g, b[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    continue
            rss = total - np.einsum("ij,ij->i", x, b)
            better = np.all(x > 0, axis=1) & np.isfinite(rss) & (rss < best_rss)
            best_rss = np.where(better, rss, best_rss)
            best_x[better] = 0.0
            best_x[np.ix_(better, subset)] = x[better]
    return combos, best_x, np.maximum(best_rss, 0.0)


def _ogden_bounds(signs, G0):
    lower = {"mu": [1e-12 * G0 if s > 0 else -math.inf for s in signs],
             "alpha": [0.02 if s > 0 else -40.0 for s in signs]}
    upper = {"mu": [math.inf if s > 0 else -1e-12 * G0 for s in signs],
             "alpha": [40.0 if s > 0 else -0.02 for s in signs]}
    return lower, upper


def _ogden_fit_starts(ctx: FitContext):
    """Starts of an Ogden fit. With data: variable projection. For fixed exponents the stress is linear
    in the moduli, so every combination of distinct exponents from a grid of both signs gets its moduli
    from a non-negative least-squares solve (mu_k alpha_k > 0), and the best few combinations are the
    starts. Without data: exponents from a grid, each term's modulus sharing G0."""
    K, G0 = ctx.terms, ctx.G0
    if ctx.data:
        grid = np.array(_OGDEN_ALPHA_GRID)
        while math.comb(grid.size, K) > _OGDEN_COMBOS_MAX:  # many terms: a coarser grid keeps the solves few
            grid = grid[::2]
        # one column per exponent: the weighted stress of a term with mu = sign(alpha), all cases stacked
        with np.errstate(all="ignore"):
            cols = np.concatenate([np.stack([np.sign(a) * ogden_stress(lam, [1.0], [a], case) * w for a in grid],
                                            axis=1) for case, lam, _, w in ctx.data], axis=0)
        target = np.concatenate([P * w for _, _, P, w in ctx.data])
        ok = np.all(np.isfinite(cols), axis=0) & np.any(cols != 0, axis=0)
        grid, cols = grid[ok], cols[:, ok]
        scale = np.linalg.norm(cols, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        cols = cols / scale  # columns of unit norm: the normal equations are well scaled
        combos, nu, rss = nonnegative_fits_of_every_combination(cols, target, K)
        order = np.argsort(rss, kind="stable")
        # a term the grid fit leaves out starts small for its own exponent (a steep term's column is huge:
        # a modulus floor in Pa would start it far too stiff)
        small = 1e-6 * float(np.linalg.norm(target))
        for c in order[:_OGDEN_STARTS_KEPT if K > 1 else 3]:
            alphas = grid[combos[c]]
            signs = np.sign(alphas)
            moduli = np.maximum(nu[c], small) / scale[combos[c]]
            values = {"mu": [float(s * max(v, 2e-12 * G0)) for s, v in zip(signs, moduli)],
                      "alpha": [float(a) for a in alphas]}
            yield FitStart(values, *_ogden_bounds(signs, G0))
        if ctx.previous is not None:  # the smaller fit plus a vanishing term of the best single exponents
            single, nu1, rss1 = nonnegative_fits_of_every_combination(cols, target, 1)
            for j in np.argsort(rss1, kind="stable")[:2]:
                a = grid[single[j, 0]]
                yield _with_vanishing_term(ctx.previous, a, np.sign(a) * max(max(nu1[j, 0], small) / scale[single[j, 0]],
                                                                             2e-12 * G0), G0)
        return
    signs_all = [(1,)] if K == 1 else [(1,) + rest for rest in itertools.product((1, -1), repeat=K - 1)]
    for signs in signs_all:
        lower, upper = _ogden_bounds(signs, G0)
        for alphas in itertools.combinations(_OGDEN_START_ALPHAS, K):
            values = {"mu": [s * 2.0 * G0 / (a * K) for s, a in zip(signs, alphas)],
                      "alpha": [s * a for s, a in zip(signs, alphas)]}
            yield FitStart(values, lower, upper)
    if ctx.previous is not None:
        for a in _OGDEN_START_ALPHAS[:2]:
            yield _with_vanishing_term(ctx.previous, a, 2.0 * G0 / a, G0)


def _with_vanishing_term(previous: dict, alpha: float, mu: float, G0: float) -> FitStart:
    """A start: the terms of a smaller fit and one more (alpha, mu / 1000), so that a fit with more terms
    is never worse than the one with fewer."""
    values = {"mu": list(np.atleast_1d(previous["mu"])) + [1e-3 * mu],
              "alpha": list(np.atleast_1d(previous["alpha"])) + [float(alpha)]}
    return FitStart(values, *_ogden_bounds(np.sign(values["alpha"]), G0))


def _gent_max_stretch(case="biaxial", mu=None, Jlim=None):
    return gent_locking_stretch(Jlim, case)


register_model(HyperelasticModel(
    "ogden", ogden_energy, ogden_stress, ogden_stress_derivative, ogden_shear_modulus,
    (Parameter("mu", "pressure", per_term=True, constraint=None, description="term moduli mu_k",
               valid=(1e-15, 1e12)),  # a term with a large exponent may have a tiny modulus
     Parameter("alpha", "dimensionless", per_term=True, constraint=None, description="term exponents alpha_k",
               valid=(1e-6, 50.0))),
    "N-term Ogden, W = sum mu_k/alpha_k (lam1^alpha_k + lam2^alpha_k + lam3^alpha_k - 3)",
    check=_ogden_check, fit_starts=_ogden_fit_starts, planar=ogden_planar, stress_gradient=ogden_stress_gradient,
))
register_model(invariant_model(
    "neo_hookean", neo_hookean, (Parameter("mu", description="shear modulus"),),
    lambda mu: np.asarray(mu, float), "neo-Hookean, W = mu/2 (I1 - 3)",
))
register_model(invariant_model(
    "mooney_rivlin", mooney_rivlin,
    (Parameter("C10", constraint=None, fit_starts=(0.4, 0.5), fit_bounds=(-math.inf, math.inf)),
     Parameter("C01", constraint=None, fit_starts=(0.1, 0.0), fit_bounds=(-math.inf, math.inf))),
    lambda C10, C01: 2.0 * (np.asarray(C10, float) + np.asarray(C01, float)),
    "Mooney-Rivlin, W = C10 (I1 - 3) + C01 (I2 - 3)",
    check=lambda C10, C01: None if np.all(np.asarray(C10) + np.asarray(C01) > 0) else (
        f"C10/C01: the shear modulus 2 (C10 + C01) must be positive, got {2 * (float(C10) + float(C01)):g} Pa"),
))
register_model(invariant_model(
    "yeoh", yeoh,
    (Parameter("C1", fit_starts=(0.5,), description="C1 (shear modulus 2 C1)"),
     Parameter("C2", constraint=None, fit_starts=(0.0, -0.01), fit_bounds=(-math.inf, math.inf)),
     Parameter("C3", constraint=None, fit_starts=(0.0, 0.001), fit_bounds=(-math.inf, math.inf))),
    lambda C1, C2, C3: 2.0 * np.asarray(C1, float) + 0.0 * np.asarray(C2, float),
    "Yeoh, W = C1 (I1-3) + C2 (I1-3)^2 + C3 (I1-3)^3",
))
register_model(invariant_model(
    "gent", gent,
    (Parameter("mu", description="shear modulus"),
     Parameter("Jlim", "dimensionless", fit_starts=(1.5, 3.0, 10.0, 100.0), fit_bounds=(1.0 + 1e-9, math.inf),
               valid=(1e-9, 1e30),
               fit_scale="locking", description="limit of I1 - 3")),
    lambda mu, Jlim: np.asarray(mu, float) + 0.0 * np.asarray(Jlim, float),
    "Gent, W = -(mu Jlim/2) ln(1 - (I1 - 3)/Jlim)", max_stretch=_gent_max_stretch,
))

register_model(invariant_model(
    "arruda_boyce", arruda_boyce,
    (Parameter("mu", fit_starts=(1.0,), description="chain modulus (shear modulus in the limit of long chains)"),
     Parameter("lambda_lock", "dimensionless", fit_starts=(1.5, 3.0, 8.0), fit_bounds=(1.0 + 1e-6, 1e3),
               fit_scale="one", valid=(1.0, 1e6), description="chain locking stretch (N = lambda_lock^2)")),
    _arruda_boyce_shear_modulus,
    "Arruda-Boyce eight-chain (five-term series), W = mu sum C_i (I1^i - 3^i) / lambda_lock^(2i-2)",
    check=lambda mu, lambda_lock: None if np.all(np.asarray(lambda_lock, float) > 1) else (
        f"lambda_lock: the chain locking stretch must exceed 1, got {float(np.ravel(lambda_lock)[0]):g}"),
))


@functools.lru_cache(maxsize=None)
def _names_second(planar) -> bool:
    """Whether a model's planar function takes ``second`` (by name: a ``**params`` would pass it on to the model)."""
    try:
        return "second" in inspect.signature(planar).parameters
    except (TypeError, ValueError):
        return False


@dataclass(frozen=True)
class Hyperelastic:
    """A model bound to its parameters (scalars, or arrays over a batch of designs).

    Scalar parameters are floats or arrays of shape (n,); term parameters are sequences of
    shape (K,) for one design or (n, K) for a batch. The load case defaults to equal-biaxial,
    the DEG cycle's.
    """

    model: str
    params: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def spec(self) -> HyperelasticModel:
        return MODELS[self.model]

    def strain_energy(self, lam, case="biaxial"):
        """W_mech [J/m^3]."""
        return self.spec.energy(np.asarray(lam, dtype=float), case=case, **self.params)

    def stress(self, lam, case="biaxial"):
        """Nominal stress of the load case [Pa] (s_mech for equal-biaxial)."""
        return self.spec.stress(np.asarray(lam, dtype=float), case=case, **self.params)

    def stress_derivative(self, lam, case="biaxial"):
        """d stress / d lam [Pa]."""
        return self.spec.stress_derivative(np.asarray(lam, dtype=float), case=case, **self.params)

    def planar(self, l1, l2, order=2, energy=True, second=SECOND):
        """W(l1, l2) and its partial derivatives (W, W_1, W_2, W_11, W_12, W_22) up to ``order`` [J/m^3, Pa]
        (W may be None without ``energy``, and a second derivative not in ``second``: a model need not compute
        what is not asked for)."""
        f = self.spec.planar
        fewer = {"second": second} if tuple(second) != SECOND and _names_second(f) else {}  # (a model's own planar
        # function may predate ``second``: it then computes them all)
        return f(np.asarray(l1, dtype=float), np.asarray(l2, dtype=float), order=order, energy=energy, **fewer,
                 **self.params)

    def shear_modulus(self):
        """Small-strain shear modulus [Pa]."""
        return self.spec.shear_modulus(**self.params)

    def max_stretch(self, case="biaxial"):
        """Largest stretch where the model is defined (inf, or e.g. the Gent locking stretch)."""
        if self.spec.max_stretch is None:
            return np.inf
        return self.spec.max_stretch(case, **self.params)

    def take(self, idx) -> "Hyperelastic":
        """The same model for a subset ``idx`` of a batch (parameters of one design are kept as they are)."""
        out = {}
        for p in self.spec.parameters:
            v = np.asarray(self.params[p.name])
            out[p.name] = v[idx] if v.ndim > (1 if p.per_term else 0) else v
        return Hyperelastic(self.model, out)

    @property
    def batch_shape(self) -> tuple:
        """The shape its parameters give what it computes beyond the stretches' own (the batch axis, or ())."""
        return np.broadcast_shapes(*(np.shape(self.params[p.name])[:-1] if p.per_term else np.shape(self.params[p.name])
                                     for p in self.spec.parameters))

    def one_design(self) -> "Hyperelastic | None":
        """The model with one design's parameters where every design of the batch has the same (None where
        they differ): what it computes is then one function of the stretches."""
        one = self.take(0)
        for p in self.spec.parameters:
            v, v0 = np.asarray(self.params[p.name]), np.asarray(one.params[p.name])
            if v.shape != np.broadcast_shapes(v.shape, v0.shape) or not np.all(v == v0):
                return None
        return one

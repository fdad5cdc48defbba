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

Adding a model is adding one function and one entry of :data:`MODELS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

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
    g = 1.0 - (I1 - 3.0) / Jlim
    zero = 0.0 * I1
    return -0.5 * mu * Jlim * np.log(g), 0.5 * mu / g, zero, 0.5 * mu / (Jlim * g**2), zero, zero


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


# --- Ogden, N terms (the seed's convention), in principal stretches ---------------------------------

#: exponents e_i of the principal stretches lam^e_i of each load case
_EXPONENTS = {"uniaxial": (1.0, -0.5, -0.5), "planar": (1.0, 0.0, -1.0), "biaxial": (1.0, 1.0, -2.0)}


def _terms(lam, *params):
    """Broadcast ``lam`` against term-indexed parameters (term axis last)."""
    lam = np.asarray(lam, dtype=float)[..., None]
    return (lam, *(np.asarray(p, dtype=float) for p in params))


def _sum_terms(x):
    """Sum over the term axis (last); a single term needs no reduction."""
    return x[..., 0] if x.shape[-1] == 1 else np.sum(x, axis=-1)


def _powers(p, case):
    """lam^(e_i alpha) for the principal stretches of a case, from p = lam^alpha (one power only)."""
    if case == "biaxial":
        q = 1.0 / (p * p)
        return ((1.0, p), (1.0, p), (-2.0, q))
    if case == "uniaxial":
        q = 1.0 / np.sqrt(p)
        return ((1.0, p), (-0.5, q), (-0.5, q))
    return ((1.0, p), (0.0, 1.0 + 0.0 * p), (-1.0, 1.0 / p))


def ogden_energy(lam, mu, alpha, case="biaxial"):
    """Ogden strain energy [J/m^3]: ``W = sum_k mu_k/alpha_k (lam1^alpha_k + lam2^alpha_k + lam3^alpha_k - 3)``.

    mu [Pa] and alpha [-] are sequences of equal length (term axis last). With this (the seed's)
    convention the small-strain shear modulus is ``sum_k mu_k alpha_k / 2``.
    Equal-biaxial: ``sum mu_k/alpha_k (2 lam^alpha_k + lam^(-2 alpha_k) - 3)``.
    """
    _check_case(case)
    lam, mu, alpha = _terms(lam, mu, alpha)
    powers = _powers(lam**alpha, case)
    return _sum_terms(mu / alpha * (sum(x for _, x in powers) - 3.0))


def ogden_stress(lam, mu, alpha, case="biaxial"):
    """Ogden nominal stress of a load case [Pa].

    ``P = sum_k mu_k sum_i e_i lam^(e_i alpha_k - 1) / m`` (m = 2 directions for equal-biaxial);
    equal-biaxial: ``s = sum mu_k (lam^(alpha_k - 1) - lam^(-2 alpha_k - 1))``.
    """
    _check_case(case)
    lam, mu, alpha = _terms(lam, mu, alpha)
    powers = _powers(lam**alpha, case)
    return _sum_terms(mu * sum(e * x for e, x in powers) / lam) / _DIRECTIONS[case]


def ogden_stress_derivative(lam, mu, alpha, case="biaxial"):
    """d P / d lam of the Ogden model along a load case [Pa]:
    ``sum_k mu_k sum_i e_i (e_i alpha_k - 1) lam^(e_i alpha_k - 2) / m``."""
    _check_case(case)
    lam, mu, alpha = _terms(lam, mu, alpha)
    powers = _powers(lam**alpha, case)
    return _sum_terms(mu * sum(e * (e * alpha - 1.0) * x for e, x in powers) / (lam * lam)) / _DIRECTIONS[case]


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


@dataclass(frozen=True)
class HyperelasticModel:
    """A registered model: its functions, its parameters and how to read them."""

    name: str
    energy: Callable
    stress: Callable
    stress_derivative: Callable
    shear_modulus: Callable
    parameters: tuple[str, ...]
    term_parameters: tuple[str, ...] = ()  # given as lists, one value per term
    dimensionless: tuple[str, ...] = ()  # the others are moduli [Pa]
    description: str = ""


def _register(name, W, shear_modulus, parameters, dimensionless=(), description=""):
    e, s, ds = _invariant_model(W)
    return HyperelasticModel(name, e, s, ds, shear_modulus, parameters, (), dimensionless, description)


MODELS: dict[str, HyperelasticModel] = {
    "ogden": HyperelasticModel(
        "ogden", ogden_energy, ogden_stress, ogden_stress_derivative, ogden_shear_modulus,
        ("mu", "alpha"), ("mu", "alpha"), ("alpha",),
        "N-term Ogden, W = sum mu_k/alpha_k (lam1^alpha_k + lam2^alpha_k + lam3^alpha_k - 3)",
    ),
    "neo_hookean": _register("neo_hookean", neo_hookean, lambda mu: np.asarray(mu, float), ("mu",),
                             description="neo-Hookean, W = mu/2 (I1 - 3)"),
    "mooney_rivlin": _register("mooney_rivlin", mooney_rivlin,
                               lambda C10, C01: 2.0 * (np.asarray(C10, float) + np.asarray(C01, float)),
                               ("C10", "C01"), description="Mooney-Rivlin, W = C10 (I1 - 3) + C01 (I2 - 3)"),
    "yeoh": _register("yeoh", yeoh, lambda C1, C2, C3: 2.0 * np.asarray(C1, float) + 0.0 * np.asarray(C2, float),
                      ("C1", "C2", "C3"), description="Yeoh, W = C1 (I1-3) + C2 (I1-3)^2 + C3 (I1-3)^3"),
    "gent": _register("gent", gent, lambda mu, Jlim: np.asarray(mu, float) + 0.0 * np.asarray(Jlim, float),
                      ("mu", "Jlim"), ("Jlim",), "Gent, W = -(mu Jlim/2) ln(1 - (I1 - 3)/Jlim)"),
}


@dataclass(frozen=True)
class Hyperelastic:
    """A model bound to its parameters (scalars, or arrays over a batch of designs).

    The load case defaults to equal-biaxial, the DEG cycle's.
    """

    model: str
    params: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def spec(self) -> HyperelasticModel:
        return MODELS[self.model]

    def strain_energy(self, lam, case="biaxial"):
        """W_mech [J/m^3]."""
        return self.spec.energy(lam, case=case, **self.params)

    def stress(self, lam, case="biaxial"):
        """Nominal stress of the load case [Pa] (s_mech for equal-biaxial)."""
        return self.spec.stress(lam, case=case, **self.params)

    def stress_derivative(self, lam, case="biaxial"):
        """d stress / d lam [Pa]."""
        return self.spec.stress_derivative(lam, case=case, **self.params)

    def shear_modulus(self):
        """Small-strain shear modulus [Pa]."""
        return self.spec.shear_modulus(**self.params)

    def max_stretch(self, case="biaxial"):
        """Largest stretch where the model is defined (inf, or the Gent locking stretch)."""
        if self.model == "gent":
            return gent_locking_stretch(self.params["Jlim"], case)
        return np.inf

    def take(self, idx) -> "Hyperelastic":
        """The same model for a subset ``idx`` of a batch."""
        return Hyperelastic(self.model, {k: np.asarray(v)[idx] for k, v in self.params.items()})

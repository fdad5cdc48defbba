"""Hyperelastic material models for an incompressible film under equal-biaxial stretch.

Each model is three pure array functions of the in-plane stretch ``lam``
(``lambda1 = lambda2 = lam``, ``lambda3 = lam**-2``):

- ``W_mech(lam)``: strain energy per unit reference volume [J/m^3],
- ``s_mech(lam) = (1/2) dW_mech/dlam``: nominal stress in each in-plane direction [Pa],
- ``ds_mech/dlam`` [Pa], used by the electromechanical-instability criterion.

Parameters broadcast against ``lam``. Multi-term parameters (Ogden ``mu_k``,
``alpha_k``) carry the term index on their *last* axis, so a batch of designs
has shape ``(n, K)`` while ``lam`` has shape ``(..., n)``.

Adding a model is adding its three functions and one entry of :data:`MODELS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

ArrayLike = np.ndarray | float


def _terms(lam, *params):
    """Broadcast ``lam`` against term-indexed parameters (term axis last)."""
    lam = np.asarray(lam, dtype=float)[..., None]
    return (lam, *(np.asarray(p, dtype=float) for p in params))


def _sum_terms(x):
    """Sum over the term axis (last); a single term needs no reduction."""
    return x[..., 0] if x.shape[-1] == 1 else np.sum(x, axis=-1)


# --- Ogden, N terms (the seed's convention: W = sum mu_k/alpha_k (...)) -------------


def ogden_energy(lam, mu, alpha):
    """Ogden strain energy, equal-biaxial [J/m^3].

    ``W = sum_k mu_k/alpha_k (2 lam^alpha_k + lam^(-2 alpha_k) - 3)``

    mu [Pa] and alpha [-] are sequences of equal length (term axis last). With this
    convention the small-strain shear modulus is ``sum_k mu_k alpha_k / 2``.
    """
    lam, mu, alpha = _terms(lam, mu, alpha)
    p = lam**alpha  # one power per term: lam^(-2 alpha) = 1 / p^2
    return _sum_terms(mu / alpha * (2.0 * p + 1.0 / (p * p) - 3.0))


def ogden_stress(lam, mu, alpha):
    """Ogden nominal stress, equal-biaxial [Pa].

    ``s = sum_k mu_k (lam^(alpha_k - 1) - lam^(-2 alpha_k - 1))``
    """
    lam, mu, alpha = _terms(lam, mu, alpha)
    p = lam**alpha
    return _sum_terms(mu * (p - 1.0 / (p * p)) / lam)


def ogden_stress_derivative(lam, mu, alpha):
    """d s / d lam of the Ogden model [Pa].

    ``ds/dlam = sum_k mu_k ((alpha_k - 1) lam^(alpha_k - 2) + (2 alpha_k + 1) lam^(-2 alpha_k - 2))``
    """
    lam, mu, alpha = _terms(lam, mu, alpha)
    p = lam**alpha
    lam2 = lam * lam
    return _sum_terms(mu * ((alpha - 1.0) * p + (2.0 * alpha + 1.0) / (p * p)) / lam2)


def ogden_shear_modulus(mu, alpha):
    """Small-strain shear modulus of the seed's Ogden convention, ``sum mu_k alpha_k / 2`` [Pa]."""
    return np.sum(np.asarray(mu, float) * np.asarray(alpha, float), axis=-1) / 2.0


# --- neo-Hookean ---------------------------------------------------------------------


def neo_hookean_energy(lam, mu):
    """neo-Hookean strain energy, equal-biaxial [J/m^3]: ``W = mu/2 (2 lam^2 + lam^-4 - 3)``; mu [Pa]."""
    lam = np.asarray(lam, dtype=float)
    return 0.5 * mu * (2.0 * lam**2 + lam**-4 - 3.0)


def neo_hookean_stress(lam, mu):
    """neo-Hookean nominal stress [Pa]: ``s = mu (lam - lam^-5)``."""
    lam = np.asarray(lam, dtype=float)
    return mu * (lam - lam**-5)


def neo_hookean_stress_derivative(lam, mu):
    """d s / d lam of the neo-Hookean model [Pa]: ``mu (1 + 5 lam^-6)``."""
    lam = np.asarray(lam, dtype=float)
    return mu * (1.0 + 5.0 * lam**-6)


def neo_hookean_shear_modulus(mu):
    """Small-strain shear modulus [Pa]: ``mu``."""
    return np.asarray(mu, dtype=float)


# --- Gent ----------------------------------------------------------------------------


def _gent_i1_minus_3(lam):
    return 2.0 * lam**2 + lam**-4 - 3.0


def gent_energy(lam, mu, Jlim):
    """Gent strain energy, equal-biaxial [J/m^3].

    ``W = -(mu Jlim / 2) ln(1 - (2 lam^2 + lam^-4 - 3) / Jlim)``; mu [Pa], Jlim [-].
    Defined while ``2 lam^2 + lam^-4 - 3 < Jlim`` (the chains' locking stretch).
    """
    lam = np.asarray(lam, dtype=float)
    return -0.5 * mu * Jlim * np.log(1.0 - _gent_i1_minus_3(lam) / Jlim)


def gent_stress(lam, mu, Jlim):
    """Gent nominal stress [Pa]: ``s = mu (lam - lam^-5) / (1 - (2 lam^2 + lam^-4 - 3)/Jlim)``."""
    lam = np.asarray(lam, dtype=float)
    return mu * (lam - lam**-5) / (1.0 - _gent_i1_minus_3(lam) / Jlim)


def gent_stress_derivative(lam, mu, Jlim):
    """d s / d lam of the Gent model [Pa]."""
    lam = np.asarray(lam, dtype=float)
    g = 1.0 - _gent_i1_minus_3(lam) / Jlim
    dg = -(4.0 * lam - 4.0 * lam**-5) / Jlim
    return mu * ((1.0 + 5.0 * lam**-6) * g - (lam - lam**-5) * dg) / g**2


def gent_shear_modulus(mu, Jlim):
    """Small-strain shear modulus [Pa]: ``mu``."""
    return np.asarray(mu, dtype=float) + 0.0 * np.asarray(Jlim, dtype=float)


def gent_locking_stretch(Jlim):
    """Equal-biaxial stretch at which the Gent energy diverges [-]: root of 2 lam^2 + lam^-4 - 3 = Jlim."""
    Jlim = np.asarray(Jlim, dtype=float)
    # Newton on f(l) = 2 l^2 + l^-4 - 3 - Jlim from above (f convex for l >= 1).
    lam = np.sqrt((Jlim + 3.0) / 2.0) + 1.0
    for _ in range(60):
        f = 2.0 * lam**2 + lam**-4 - 3.0 - Jlim
        lam = lam - f / (4.0 * lam - 4.0 * lam**-5)
    return lam


# --- registry ------------------------------------------------------------------------


@dataclass(frozen=True)
class HyperelasticModel:
    """A registered model: its functions and the names of its parameters."""

    name: str
    energy: Callable
    stress: Callable
    stress_derivative: Callable
    shear_modulus: Callable
    parameters: tuple[str, ...]
    term_parameters: tuple[str, ...] = ()  # parameters given as lists (one value per term)
    description: str = ""


MODELS: dict[str, HyperelasticModel] = {
    "ogden": HyperelasticModel(
        "ogden", ogden_energy, ogden_stress, ogden_stress_derivative, ogden_shear_modulus,
        ("mu", "alpha"), ("mu", "alpha"),
        "N-term Ogden, W = sum mu_k/alpha_k (2 lam^alpha_k + lam^-2alpha_k - 3)",
    ),
    "neo_hookean": HyperelasticModel(
        "neo_hookean", neo_hookean_energy, neo_hookean_stress, neo_hookean_stress_derivative,
        neo_hookean_shear_modulus, ("mu",), (), "neo-Hookean, W = mu/2 (I1 - 3)",
    ),
    "gent": HyperelasticModel(
        "gent", gent_energy, gent_stress, gent_stress_derivative, gent_shear_modulus,
        ("mu", "Jlim"), (), "Gent, W = -(mu Jlim/2) ln(1 - (I1 - 3)/Jlim)",
    ),
}


@dataclass(frozen=True)
class Hyperelastic:
    """A model bound to its parameters (scalars, or arrays over a batch of designs)."""

    model: str
    params: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def spec(self) -> HyperelasticModel:
        return MODELS[self.model]

    def strain_energy(self, lam):
        """W_mech [J/m^3]."""
        return self.spec.energy(lam, **self.params)

    def stress(self, lam):
        """s_mech [Pa]."""
        return self.spec.stress(lam, **self.params)

    def stress_derivative(self, lam):
        """d s_mech / d lam [Pa]."""
        return self.spec.stress_derivative(lam, **self.params)

    def shear_modulus(self):
        """Small-strain shear modulus [Pa]."""
        return self.spec.shear_modulus(**self.params)

    def max_stretch(self):
        """Largest stretch where the model is defined (inf, or the Gent locking stretch)."""
        if self.model == "gent":
            return gent_locking_stretch(self.params["Jlim"])
        return np.inf

    def take(self, idx) -> "Hyperelastic":
        """The same model for a subset ``idx`` of a batch."""
        return Hyperelastic(self.model, {k: np.asarray(v)[idx] for k, v in self.params.items()})

"""Stretch-dependent electrical breakdown field.

The seed fits the *true* breakdown field of VHB 4910 as a cubic in stretch,
``E_B(lam) = -0.16667 lam^3 + 2.5257 lam^2 + 9.7024 lam + 16.4`` [MV/m]. A fit
holds only over the stretches of its data (``stretch_range``).

Coefficients are stored highest power first, in V/m; a batch of designs has
shape ``(n, P)``, evaluated against stretches of shape ``(..., n)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _horner(coefficients, lam):
    lam = np.asarray(lam, dtype=float)
    coefficients = np.asarray(coefficients, dtype=float)
    if coefficients.shape[-1] == 0:
        return np.zeros(np.broadcast_shapes(lam.shape, coefficients.shape[:-1]))
    out = 0.0 * lam + coefficients[..., 0]  # (the zeros' first step: the same operations, no zeros made)
    for k in range(1, coefficients.shape[-1]):
        out = out * lam + coefficients[..., k]
    return out


def _poly_derivative(coefficients):
    c = np.asarray(coefficients, dtype=float)
    degree = c.shape[-1] - 1
    if degree == 0:
        return np.zeros_like(c)
    powers = np.arange(degree, 0, -1, dtype=float)
    return c[..., :-1] * powers


def _poly_square(coefficients):
    """Coefficients (highest first) of p(lam)**2, batched over leading axes."""
    c = np.asarray(coefficients, dtype=float)
    P = c.shape[-1]
    out = np.zeros(c.shape[:-1] + (2 * P - 1,))
    for i in range(P):
        out[..., i : i + P] += c[..., i : i + 1] * c
    return out


@dataclass(frozen=True)
class BreakdownFit:
    """True breakdown field ``E_B(lam)`` as a polynomial in stretch.

    coefficients_V_per_m: highest power first [V/m], shape ``(P,)`` or ``(n, P)``.
    stretch_range: ``(low, high)`` stretches over which the fit holds [-].
    """

    coefficients_V_per_m: np.ndarray
    stretch_range: tuple[float, float] = (1.0, np.inf)

    def field(self, lam):
        """E_B(lam) [V/m]."""
        return _horner(self.coefficients_V_per_m, lam)

    def derivative(self, lam):
        """d E_B / d lam [V/m]."""
        return _horner(_poly_derivative(self.coefficients_V_per_m), lam)

    def square_over_stretch_antiderivative(self, lam):
        """An antiderivative of ``E_B(lam)**2 / lam`` [V^2/m^2].

        With ``E_B^2 = sum_k c_k lam^k`` it is ``c_0 ln(lam) + sum_{k>=1} c_k lam^k / k``:
        the exact integral along the breakdown boundary, no quadrature.
        """
        sq = _poly_square(self.coefficients_V_per_m)  # highest first, degree 2P-2
        degree = sq.shape[-1] - 1
        lam = np.asarray(lam, dtype=float)
        c0 = sq[..., -1]
        # sum_{k>=1} c_k lam^k / k, by Horner on coefficients c_k / k (highest first), times lam
        k = np.arange(degree, 0, -1, dtype=float)
        higher = _horner(sq[..., :-1] / k, lam) * lam if degree > 0 else 0.0
        return c0 * np.log(lam) + higher

    def take(self, idx) -> "BreakdownFit":
        c = np.asarray(self.coefficients_V_per_m)
        return BreakdownFit(c[idx] if c.ndim > 1 else c, self.stretch_range)

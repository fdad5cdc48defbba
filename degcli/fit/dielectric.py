"""Dielectric properties from data: the breakdown polynomial and the permittivity."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..config import VACUUM_PERMITTIVITY_F_PER_M
from ..errors import Words


@dataclass
class BreakdownFitResult:
    """coefficients_V_per_m: highest power first [V/m]; stretch_range: the data's [-]."""

    coefficients_V_per_m: list[float]
    stderr_V_per_m: list[float]
    stretch_range: tuple[float, float]
    r2: float
    rmse_V_per_m: float
    stretch: np.ndarray
    field_V_per_m: np.ndarray
    warnings: list[str] = field(default_factory=list)
    #: the coefficients' covariance [(V/m)^2], highest power first
    covariance: "np.ndarray | None" = None
    #: the corrected Akaike information criterion of each degree the data can take (degree -> AICc; lower
    #: is better): how many coefficients the data support
    aicc: dict = field(default_factory=dict)
    #: the degree with the lowest AICc
    best_degree: int | None = None

    def predict(self, lam):
        return np.polyval(self.coefficients_V_per_m, lam)


def fit_breakdown(stretch, field_V_per_m, degree=3) -> BreakdownFitResult:
    """Least-squares polynomial of the true breakdown field in stretch (numpy.polynomial)."""
    from numpy.polynomial import Polynomial

    lam = np.asarray(stretch, float)
    E = np.asarray(field_V_per_m, float)
    poly = Polynomial.fit(lam, E, degree).convert()
    coef_low = np.zeros(degree + 1)
    coef_low[: poly.coef.size] = poly.coef
    coefficients = coef_low[::-1]
    X = np.vander(lam, degree + 1)  # highest power first
    resid = E - X @ coefficients
    dof = max(lam.size - degree - 1, 1)
    s2 = float(resid @ resid) / dof
    cov = s2 * np.linalg.pinv(X.T @ X)
    ss_tot = float(np.sum((E - E.mean()) ** 2))
    out = BreakdownFitResult(
        [float(c) for c in coefficients], [float(v) for v in np.sqrt(np.maximum(np.diag(cov), 0.0))],
        (float(lam.min()), float(lam.max())), 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else np.nan,
        float(np.sqrt(np.mean(resid**2))), lam, E, covariance=cov)
    grid = np.linspace(lam.min(), lam.max(), 500)
    fitted = np.polyval(coefficients, grid)
    if np.any(fitted <= 0):
        out.warnings.append(f"the fitted breakdown field is not positive at stretch {grid[np.argmax(fitted <= 0)]:.4g}, "
                            "inside the data's range")
    slope = np.polyval(np.polyder(coefficients), grid)
    if np.any(slope < 0):
        out.warnings.append(f"the fitted breakdown field decreases with stretch from {grid[np.argmax(slope < 0)]:.4g}, "
                            "inside the data's range")
    out.aicc = breakdown_degrees(lam, E)
    if out.aicc:
        out.best_degree = min(out.aicc, key=out.aicc.get)
        best, mine = out.aicc[out.best_degree], out.aicc.get(degree)
        worst = max((e / abs(c) for c, e in zip(out.coefficients_V_per_m, out.stderr_V_per_m) if c), default=0.0)
        exact = out.rmse_V_per_m <= 1e-9 * float(np.max(np.abs(E)))  # residuals at round-off: nothing to weigh
        if out.best_degree != degree and (mine is None or mine - best > 2.0) and not exact:
            out.warnings.append(Words(lambda p:
                f"degree {out.best_degree} is better supported by these {lam.size} points than degree {degree} "
                f"(AICc {best:.1f} against {'n/a' if mine is None else f'{mine:.1f}'}; lower is better)"
                + (f", and the degree-{degree} coefficients are uncertain to {worst:.0%}" if worst > 0.5 else "")
                + f": use {p('degree')} {out.best_degree}"))
    return out


def breakdown_degrees(lam, E, highest: int = 5) -> dict[int, float]:
    """AICc = n ln(RSS / n) + 2k + 2k(k + 1) / (n - k - 1) (k = degree + 1 coefficients) of each polynomial
    degree from 0 up to ``highest`` that leaves the data at least two degrees of freedom."""
    n = lam.size
    out = {}
    for d in range(0, highest + 1):
        k = d + 1
        if n - k - 1 < 1:
            break
        X = np.vander(lam, k)
        c, *_ = np.linalg.lstsq(X, E, rcond=None)
        rss = float(np.sum((E - X @ c) ** 2))
        out[d] = n * np.log(max(rss, 1e-300) / n) + 2 * k + 2 * k * (k + 1) / (n - k - 1)
    return out


@dataclass
class PermittivityFitResult:
    permittivity_F_per_m: float
    stderr_F_per_m: float
    r2: float
    rmse_F: float
    capacitance_F: np.ndarray
    geometric_factor_m: np.ndarray  # lam^4 A0 / L3

    @property
    def relative_permittivity(self) -> float:
        return self.permittivity_F_per_m / VACUUM_PERMITTIVITY_F_PER_M

    @property
    def relative_stderr(self) -> float:
        return self.stderr_F_per_m / VACUUM_PERMITTIVITY_F_PER_M


def fit_permittivity(capacitance_F, area_m2, thickness_m, stretch=None) -> PermittivityFitResult:
    """Permittivity from capacitance, ``C = eps lam^4 A0 / L3`` (lam = 1 without a stretch column):
    the least-squares slope through the origin, with its standard error."""
    C = np.asarray(capacitance_F, float)
    lam = np.ones_like(C) if stretch is None else np.asarray(stretch, float)
    x = lam**4 * area_m2 / thickness_m
    eps = float(np.sum(x * C) / np.sum(x * x))
    resid = C - eps * x
    dof = max(C.size - 1, 1)
    se = float(np.sqrt(float(resid @ resid) / dof / np.sum(x * x)))
    ss_tot = float(np.sum((C - C.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else np.nan
    return PermittivityFitResult(eps, se, r2, float(np.sqrt(np.mean(resid**2))), C, x)

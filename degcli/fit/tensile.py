"""Hyperelastic parameters from a tensile test: bounded least squares, several starts, standard errors."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.materials import LOAD_CASES, MODELS, FitContext, Hyperelastic

#: small-strain slope of each load case, P ~ k G (lam - 1)
_NEO_SHAPE = {"uniaxial": lambda l: l - l**-2, "planar": lambda l: l - l**-3, "biaxial": lambda l: l - l**-5}


@dataclass
class FitResult:
    """A fitted model. parameters/stderr: name -> float or list (SI); r2 [-]; rmse_Pa [Pa]."""

    model: str
    parameters: dict
    stderr: dict
    r2: float
    rmse_Pa: float
    shear_modulus_Pa: float
    case: str
    stretch: np.ndarray
    stress_Pa: np.ndarray
    warnings: list[str] = field(default_factory=list)

    @property
    def material(self) -> Hyperelastic:
        return Hyperelastic(self.model, {k: np.asarray(v, float) for k, v in self.parameters.items()})

    def predict(self, lam):
        return self.material.stress(lam, self.case)


class _Layout:
    """A model's parameters <-> one vector for least squares (term parameters take one entry per term)."""

    def __init__(self, model: str, terms: int):
        self.spec = MODELS[model]
        self.terms = terms
        self.sizes = [(p.name, terms if p.per_term else 0) for p in self.spec.parameters]

    def flat(self, values: dict) -> np.ndarray:
        out = []
        for name, k in self.sizes:
            out += list(values[name]) if k else [values[name]]
        return np.array(out, float)

    def params(self, theta) -> dict:
        out, j = {}, 0
        for name, k in self.sizes:
            if k:
                out[name] = np.asarray(theta[j:j + k], float)
                j += k
            else:
                out[name] = float(theta[j])
                j += 1
        return out

    def lists(self, theta) -> dict:
        """Plain floats and lists, as a FitResult holds them."""
        return {k: [float(x) for x in v] if isinstance(v, np.ndarray) else float(v)
                for k, v in self.params(theta).items()}

    @property
    def size(self) -> int:
        return sum(k or 1 for _, k in self.sizes)


def parameter_count(model: str, terms: int = 1) -> int:
    """The number of fitted numbers of a model with ``terms`` terms."""
    return _Layout(model, terms).size


def fit_tensile(stretch, stress_Pa, model="ogden", terms=1, case="uniaxial", relative=False) -> FitResult:
    """Fit a model to nominal stress vs stretch of one load case.

    Starts and bounds come from the model's registry entry (``core.materials``). Residuals are
    absolute [Pa], or relative to the measured stress (``relative``; points at zero stress are
    weighted by 1e-3 of the largest stress). Standard errors come from the Jacobian at the
    solution, ``cov = s^2 (J^T J)^-1`` with ``s^2`` the residual variance.
    """
    from scipy.optimize import least_squares

    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}")
    if case not in LOAD_CASES:
        raise ValueError(f"unknown load case {case!r}")
    lam = np.asarray(stretch, float)
    P = np.asarray(stress_Pa, float)
    shape = _NEO_SHAPE[case](lam)
    G0 = float(np.sum(shape * P) / np.sum(shape**2))
    if not G0 > 0:
        G0 = float(np.max(np.abs(P))) or 1.0
    layout = _Layout(model, terms if MODELS[model].has_terms else 1)
    ctx = FitContext(G0, layout.terms, case, float(lam.max()))
    weight = 1.0 / np.maximum(np.abs(P), 1e-3 * np.max(np.abs(P))) if relative else np.full_like(P, 1.0 / G0)

    def residual(theta):
        with np.errstate(all="ignore"):
            model_P = Hyperelastic(model, layout.params(theta)).stress(lam, case)
        r = (model_P - P) * weight
        return np.where(np.isfinite(r), r, 1e6)

    best = None
    for start in MODELS[model].starts(ctx):
        lo, hi = layout.flat(start.lower), layout.flat(start.upper)
        theta0 = layout.flat(start.values)
        theta0 = np.clip(theta0, lo + 1e-12 * np.abs(theta0), hi)
        try:
            res = least_squares(residual, theta0, bounds=(lo, hi), x_scale="jac", ftol=1e-15, xtol=1e-15,
                                gtol=1e-15, max_nfev=4000)
        except ValueError:
            continue
        if best is None or res.cost < best.cost:
            best = res
    if best is None:
        from .data import DataError

        raise DataError(f"no start of the {model} fit converged on this data; check its units and range")
    res = best
    n, p = lam.size, res.x.size
    dof = max(n - p, 1)
    s2 = 2.0 * res.cost / dof
    J = res.jac
    cov = s2 * np.linalg.pinv(J.T @ J)
    norms = np.linalg.norm(J, axis=0)
    sv = np.linalg.svd(J / np.where(norms > 0, norms, 1.0), compute_uv=False)
    rank_deficient = bool(sv.size and (sv[-1] < 1e-4 * sv[0] or np.any(norms == 0)))  # FD Jacobian: ~1e-8 noise
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    parameters, stderr = layout.lists(res.x), layout.lists(se)
    mat = Hyperelastic(model, layout.params(res.x))
    fitted = mat.stress(lam, case)
    ss_res = float(np.sum((fitted - P) ** 2))
    ss_tot = float(np.sum((P - P.mean()) ** 2))
    out = FitResult(model, parameters, stderr, 1.0 - ss_res / ss_tot if ss_tot > 0 else np.nan,
                    float(np.sqrt(ss_res / n)), float(mat.shear_modulus()), case, lam, P)
    if rank_deficient:
        out.warnings.append(f"this {case} data cannot separate the {model} parameters (the fit's Jacobian is "
                            "rank-deficient): their standard errors are meaningless; fit another load case too")
    out.warnings += _warnings(out)
    return out


def _warnings(fit: FitResult) -> list[str]:
    out = []
    for name, v in fit.parameters.items():
        vals = v if isinstance(v, list) else [v]
        errs = fit.stderr[name] if isinstance(fit.stderr[name], list) else [fit.stderr[name]]
        for k, (x, e) in enumerate(zip(vals, errs)):
            label = f"{name}.{k}" if isinstance(v, list) else name
            if x != 0 and abs(e / x) > 0.5:
                out.append(f"{label} is poorly determined: standard error {abs(e / x):.0%} of its value")
    grid = np.linspace(fit.stretch.min(), fit.stretch.max(), 400)
    with np.errstate(all="ignore"):
        d = fit.material.stress_derivative(grid, fit.case)
    if np.any(~(d > 0)):
        out.append(f"the fitted stress-stretch curve is not monotonic in the fitted range "
                   f"(it turns at stretch {grid[np.argmax(~(d > 0))]:.4g})")
    return out

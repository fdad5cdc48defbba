"""Hyperelastic parameters from a tensile test: bounded least squares, several starts, standard errors."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from ..core.materials import LOAD_CASES, MODELS, Hyperelastic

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


def _ogden_unpack(theta, signs):
    m, a = theta[0::2], theta[1::2]
    s = np.asarray(signs, float)
    return {"mu": s * m, "alpha": s * a}


class _Problem:
    """Parameter vector <-> model parameters, bounds and starting points for one model."""

    def __init__(self, model, terms, G0, lam_max, case):
        self.model, self.terms, self.G0 = model, terms, G0
        self.lam_max, self.case = lam_max, case

    def starts(self):
        G0 = self.G0
        if self.model == "ogden":
            grid = (0.5, 1.0, 2.0, 3.0, 5.0, 8.0)
            sign_sets = [(1,)] if self.terms == 1 else [
                (1,) + rest for rest in itertools.product((1, -1), repeat=self.terms - 1)]
            for signs in sign_sets:
                for alphas in itertools.combinations(grid, self.terms):
                    theta = []
                    for a in alphas:
                        theta += [2.0 * G0 / (a * self.terms), a]
                    yield signs, np.array(theta)
        elif self.model == "neo_hookean":
            yield None, np.array([G0])
        elif self.model == "mooney_rivlin":
            yield None, np.array([0.4 * G0, 0.1 * G0])
            yield None, np.array([0.5 * G0, 0.0])
        elif self.model == "yeoh":
            yield None, np.array([0.5 * G0, 0.0, 0.0])
            yield None, np.array([0.5 * G0, -0.01 * G0, 0.001 * G0])
        elif self.model == "gent":
            from ..core.materials import invariants

            i1max = float(invariants(self.lam_max, self.case)[0]) - 3.0
            for f in (1.5, 3.0, 10.0, 100.0):
                yield None, np.array([G0, f * i1max])

    def bounds(self):
        big = np.inf
        if self.model == "ogden":
            lo = [1e-12 * self.G0, 0.02] * self.terms
            hi = [big, 40.0] * self.terms
            return lo, hi
        if self.model == "neo_hookean":
            return [0.0], [big]
        if self.model == "mooney_rivlin":
            return [-big, -big], [big, big]
        if self.model == "yeoh":
            return [0.0, -big, -big], [big, big, big]
        from ..core.materials import invariants

        i1max = float(invariants(self.lam_max, self.case)[0]) - 3.0
        return [0.0, i1max * (1.0 + 1e-9)], [big, big]

    def params(self, theta, signs):
        if self.model == "ogden":
            return _ogden_unpack(theta, signs)
        return dict(zip(MODELS[self.model].parameters, theta))


def fit_tensile(stretch, stress_Pa, model="ogden", terms=1, case="uniaxial", relative=False) -> FitResult:
    """Fit a model to nominal stress vs stretch of one load case.

    Residuals are absolute [Pa], or relative to the measured stress (``relative``; points at
    zero stress are weighted by 1e-3 of the largest stress). Standard errors come from the
    Jacobian at the solution, ``cov = s^2 (J^T J)^-1`` with ``s^2`` the residual variance.
    """
    from scipy.optimize import least_squares

    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}")
    if case not in LOAD_CASES:
        raise ValueError(f"unknown load case {case!r}")
    lam = np.asarray(stretch, float)
    P = np.asarray(stress_Pa, float)
    shape = _NEO_SHAPE[case](lam)
    k = {"uniaxial": 1.0, "planar": 1.0, "biaxial": 1.0}[case]
    G0 = float(np.sum(shape * P) / np.sum(shape**2)) / k
    if not G0 > 0:
        G0 = float(np.max(np.abs(P))) or 1.0
    prob = _Problem(model, terms, G0, float(lam.max()), case)
    weight = 1.0 / np.maximum(np.abs(P), 1e-3 * np.max(np.abs(P))) if relative else np.full_like(P, 1.0 / G0)

    best = None
    lo, hi = prob.bounds()
    for signs, theta0 in prob.starts():
        theta0 = np.clip(theta0, np.array(lo) + 1e-12 * np.abs(theta0), hi)

        def residual(theta, signs=signs):
            with np.errstate(all="ignore"):
                model_P = Hyperelastic(model, prob.params(theta, signs)).stress(lam, case)
            r = (model_P - P) * weight
            return np.where(np.isfinite(r), r, 1e6)

        try:
            res = least_squares(residual, theta0, bounds=(lo, hi), x_scale="jac", ftol=1e-15, xtol=1e-15,
                                gtol=1e-15, max_nfev=4000)
        except ValueError:
            continue
        if best is None or res.cost < best[0].cost:
            best = (res, signs)
    res, signs = best
    params = prob.params(res.x, signs)
    n, p = lam.size, res.x.size
    dof = max(n - p, 1)
    s2 = 2.0 * res.cost / dof
    J = res.jac
    cov = s2 * np.linalg.pinv(J.T @ J)
    norms = np.linalg.norm(J, axis=0)
    sv = np.linalg.svd(J / np.where(norms > 0, norms, 1.0), compute_uv=False)
    rank_deficient = bool(sv.size and (sv[-1] < 1e-4 * sv[0] or np.any(norms == 0)))  # FD Jacobian: ~1e-8 noise
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    if model == "ogden":
        stderr = {"mu": list(se[0::2]), "alpha": list(se[1::2])}
        parameters = {"mu": [float(v) for v in params["mu"]], "alpha": [float(v) for v in params["alpha"]]}
    else:
        stderr = {name: float(v) for name, v in zip(MODELS[model].parameters, se)}
        parameters = {name: float(v) for name, v in params.items()}
    mat = Hyperelastic(model, {k2: np.asarray(v) for k2, v in parameters.items()})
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

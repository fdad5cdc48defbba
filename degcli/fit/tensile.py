"""Hyperelastic parameters from a tensile test: bounded least squares, several starts, standard errors."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.materials import LOAD_CASES, MODELS, FitContext, Hyperelastic
from ..errors import Words

#: small-strain slope of each load case, P ~ k G (lam - 1)
_NEO_SHAPE = {"uniaxial": lambda l: l - l**-2, "planar": lambda l: l - l**-3, "biaxial": lambda l: l - l**-5}


@dataclass(frozen=True)
class LoadCase:
    """The data of one load case: stretch [-], nominal stress [Pa], the case's name, its weight in a joint
    fit and where it came from."""

    case: str
    stretch: np.ndarray
    stress_Pa: np.ndarray
    weight: float = 1.0
    source: str = ""


@dataclass(frozen=True)
class CaseFit:
    """How well the fit follows one load case: R^2 [-], RMSE [Pa], points, stretch range [-]."""

    case: str
    source: str
    points: int
    weight: float
    r2: float
    rmse_Pa: float
    stretch_range: tuple[float, float]


@dataclass
class FitResult:
    """A fitted model. parameters/stderr: name -> float or list (SI; a standard error is inf for a
    parameter the data cannot determine); r2 [-], rmse_Pa [Pa] over every point; cases: the data of
    each load case and ``per_case`` how well it is followed; fewer_terms: a fit with one term less,
    when a term turned out dead or duplicate (else None); seconds: the time the fit took."""

    model: str
    parameters: dict
    stderr: dict
    r2: float
    rmse_Pa: float
    shear_modulus_Pa: float
    cases: list
    per_case: list = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    undetermined: list[str] = field(default_factory=list)
    fewer_terms: "FitResult | None" = None
    seconds: float = 0.0
    #: the parameters' covariance (SI, in the order of ``covariance_names``: ``mu.0``, ``alpha.0``, ...); None
    #: when some parameter is undetermined
    covariance: "np.ndarray | None" = None
    covariance_names: list[str] = field(default_factory=list)

    @property
    def material(self) -> Hyperelastic:
        return Hyperelastic(self.model, {k: np.asarray(v, float) for k, v in self.parameters.items()})

    @property
    def case(self) -> str:
        """The load case (the first one of a joint fit)."""
        return self.cases[0].case

    @property
    def stretch(self) -> np.ndarray:
        return np.concatenate([c.stretch for c in self.cases])

    @property
    def stress_Pa(self) -> np.ndarray:
        return np.concatenate([c.stress_Pa for c in self.cases])

    @property
    def terms(self) -> int:
        return max((len(v) for v in self.parameters.values() if isinstance(v, list)), default=1)

    def predict(self, lam, case: str | None = None):
        return self.material.stress(lam, case or self.case)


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

    def canonical(self, theta) -> np.ndarray:
        """theta with the terms in a fixed order: the largest |product of a term's parameters| (Ogden's
        |mu_k alpha_k|, twice its share of the shear modulus) first."""
        per = [(j, k) for j, (_, k) in enumerate(self.sizes) if k]
        if not per or self.terms < 2:
            return np.asarray(theta, float)
        starts = np.cumsum([0] + [k or 1 for _, k in self.sizes])
        blocks = [np.asarray(theta[starts[j]:starts[j] + k]) for j, k in per]
        order = np.argsort(-np.abs(np.prod(blocks, axis=0)), kind="stable")
        out = np.array(theta, float)
        for (j, k), b in zip(per, blocks):
            out[starts[j]:starts[j] + k] = b[order]
        return out

    def typical(self, G0: float) -> np.ndarray:
        """The usual magnitude of each entry: G0 for a modulus, 1 for a number."""
        dims = [self.spec.parameter(name).dimension for name, k in self.sizes for _ in range(k or 1)]
        return np.array([G0 if d == "pressure" else 1.0 for d in dims])

    def names(self) -> list[str]:
        """The flat vector's entries by name (``mu.0``, ``alpha.1``, ``Jlim``)."""
        return [name if not k else f"{name}.{i}" for name, k in self.sizes for i in range(k or 1)]


def parameter_count(model: str, terms: int = 1) -> int:
    """The number of fitted numbers of a model with ``terms`` terms."""
    return _Layout(model, terms).size


def fit_tensile(stretch, stress_Pa, model="ogden", terms=1, case="uniaxial", relative=False) -> FitResult:
    """Fit a model to nominal stress vs stretch of one load case (see :func:`fit_load_cases`)."""
    return fit_load_cases([LoadCase(case, np.asarray(stretch, float), np.asarray(stress_Pa, float))], model,
                          terms, relative)


def _case_weights(c: LoadCase, G0: float, relative: bool) -> np.ndarray:
    """Residual weights of a case's points: 1/G0 (absolute) or 1/|stress| (relative; points at zero stress
    by 1e-3 of the largest), times the case's weight, divided by sqrt(points) so that a case counts by
    its weight, not by how many points it has."""
    P = c.stress_Pa
    base = 1.0 / np.maximum(np.abs(P), 1e-3 * np.max(np.abs(P))) if relative else np.full_like(P, 1.0 / G0)
    return base * np.sqrt(c.weight / P.size)


#: iterations per parameter of every start's first refinement, and how many of the best go on to convergence
_SHORT_ITERATIONS = 12
_FINALISTS = 4


def fit_load_cases(cases, model="ogden", terms=1, relative=False, _check_terms=True,
                   _data_starts=True) -> FitResult:
    """Fit one parameter set of a model to the data of one or several load cases at once.

    Starts and bounds come from the model's registry entry (``core.materials``; Ogden's from variable
    projection over a grid of exponents). Residuals are absolute [Pa] or relative to the measured stress
    (``relative``); each case counts by its weight. Standard errors: ``cov = s^2 (J^T J)^-1`` from the SVD
    of the column-scaled Jacobian at the solution (central differences); a parameter along a direction
    the data do not determine gets an infinite standard error and is listed in ``undetermined``. A term
    of a multi-term fit that is dead (its modulus at the bound) or duplicates another (the same exponent)
    is reported, with the fit of one term less.
    """
    import time

    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}")
    cases = list(cases)
    for c in cases:
        if c.case not in LOAD_CASES:
            raise ValueError(f"unknown load case {c.case!r}")
    # the small-strain modulus of the data: a neo-Hookean fit of every case at once
    num = sum(float(np.sum(_NEO_SHAPE[c.case](c.stretch) * c.stress_Pa)) for c in cases)
    den = sum(float(np.sum(_NEO_SHAPE[c.case](c.stretch) ** 2)) for c in cases)
    G0 = num / den if den > 0 else 0.0
    if not G0 > 0:
        G0 = max(float(np.max(np.abs(c.stress_Pa))) for c in cases) or 1.0
    layout = _Layout(model, terms if MODELS[model].has_terms else 1)
    weights = [_case_weights(c, G0, relative) for c in cases]
    data = tuple((c.case, c.stretch, c.stress_Pa, w) for c, w in zip(cases, weights))
    lam_max = max(float(c.stretch.max()) for c in cases)
    lower_fit = None
    if _check_terms and layout.terms > 1:
        # the fit with one term less: a start of this one (see the model's fit_starts), and what a dead
        # or duplicate term is compared with
        lower_fit = fit_load_cases(cases, model, layout.terms - 1, relative, _data_starts=_data_starts)
    # _data_starts=False: the starts that ignore the data (the benchmark's baseline)
    ctx = FitContext(G0, layout.terms, cases[0].case, lam_max, data if _data_starts else (),
                     None if lower_fit is None else lower_fit.parameters)
    target = np.concatenate([c.stress_Pa * w for c, w in zip(cases, weights)])

    def predicted(theta):
        mat = Hyperelastic(model, layout.params(theta))
        with np.errstate(all="ignore"):
            return np.concatenate([mat.stress(c.stretch, c.case) * w for c, w in zip(cases, weights)])

    def residual(theta):
        r = predicted(theta) - target
        return np.where(np.isfinite(r), r, 1e6)

    gradient = MODELS[model].stress_gradient

    def jacobian(theta):
        """The residuals' Jacobian from the model's closed form (columns in the layout's order)."""
        params = layout.params(theta)
        blocks = []
        for c, w in zip(cases, weights):
            with np.errstate(all="ignore"):
                g = gradient(c.stretch, case=c.case, **params)
            blocks.append(np.column_stack([np.asarray(g[name]).reshape(c.stretch.size, -1) for name, _ in
                                           layout.sizes]) * w[:, None])
        jac = np.concatenate(blocks, axis=0)
        return np.where(np.isfinite(jac), jac, 0.0)

    def refine(theta0, lo, hi, iterations):
        try:
            return least_squares(residual, theta0, jac=jacobian if gradient is not None else "2-point",
                                 bounds=(lo, hi), x_scale="jac", ftol=1e-12, xtol=1e-12,
                                 gtol=1e-12, max_nfev=iterations * theta0.size)
        except ValueError:
            return None

    # every start a short refinement; the best few on to convergence (most starts of a multi-term fit lead to
    # the same few optima, and a refinement costs the same whichever it reaches)
    tried = []
    for start in MODELS[model].starts(ctx):
        lo, hi = layout.flat(start.lower), layout.flat(start.upper)
        theta0 = layout.flat(start.values)
        theta0 = np.clip(theta0, lo + 1e-12 * np.abs(theta0), hi)
        res = refine(theta0, lo, hi, _SHORT_ITERATIONS)
        if res is not None:
            tried.append((res.cost, len(tried), res, lo, hi))
    best = None
    for _, _, res, lo, hi in sorted(tried, key=lambda t: t[:2])[:_FINALISTS]:
        if res.status == 0:  # stopped short: on to convergence
            res = refine(res.x, lo, hi, 60) or res
        if best is None or res.cost < best.cost:
            best = res
    if best is None:
        from .data import DataError

        raise DataError(f"no start of the {model} fit converged on this data; check its units and range")
    theta = layout.canonical(best.x)
    n, p = target.size, theta.size
    # the variance of each case's weighted residuals, from its own residuals (cases may differ in noise)
    r = residual(theta)
    sizes = [c.stretch.size for c in cases]
    parts = np.split(r, np.cumsum(sizes)[:-1])
    row_var = np.concatenate([np.full(k, np.sum(rc**2) / max(k - p * k / n, 1e-9 * k))
                              for rc, k in zip(parts, sizes)])
    se, null, cov = _standard_errors(residual, theta, row_var, layout, G0)
    parameters, stderr = layout.lists(theta), layout.lists(se)
    mat = Hyperelastic(model, layout.params(theta))
    per_case = []
    ss_res_all = ss_tot_all = 0.0
    n_all = 0
    for c in cases:
        fitted = mat.stress(c.stretch, c.case)
        ss_res = float(np.sum((fitted - c.stress_Pa) ** 2))
        ss_tot = float(np.sum((c.stress_Pa - c.stress_Pa.mean()) ** 2))
        ss_res_all += ss_res
        ss_tot_all += ss_tot
        n_all += c.stretch.size
        per_case.append(CaseFit(c.case, c.source, int(c.stretch.size), c.weight,
                                1.0 - ss_res / ss_tot if ss_tot > 0 else np.nan, float(np.sqrt(ss_res / c.stretch.size)),
                                (float(c.stretch.min()), float(c.stretch.max()))))
    out = FitResult(model, parameters, stderr, 1.0 - ss_res_all / ss_tot_all if ss_tot_all > 0 else np.nan,
                    float(np.sqrt(ss_res_all / n_all)), float(mat.shear_modulus()), cases, per_case)
    out.undetermined = null
    out.covariance = cov
    out.covariance_names = layout.names()
    what = "+".join(c.case for c in cases)
    if null:
        out.warnings.append(f"this {what} data cannot determine {', '.join(null)} of the {model} model (the fit's "
                            "Jacobian is rank-deficient there): their standard errors are infinite; "
                            "fit another load case too")
    out.warnings += _warnings(out)
    if model == "ogden" and all(c.case == "planar" for c in cases):
        out.warnings.append("pure shear cannot tell an Ogden term (mu, alpha) from (-mu, -alpha): both give the same "
                            "planar stress and differ in every other load case; fit another load case too")
    if lower_fit is not None:
        reason = _dead_or_duplicate(out, G0)
        sound = lower_fit
        while sound.fewer_terms is not None:  # that one may have a term too many as well
            sound = sound.fewer_terms
        # a term too many only when the smaller fit follows the data as well (RMSE within 1 %)
        if reason and sound.rmse_Pa <= 1.01 * out.rmse_Pa + 1e-12 * max(abs(out.shear_modulus_Pa), 1.0):
            out.fewer_terms = sound
            out.warnings.append(Words(lambda p: f"{reason}: this is a fit with fewer terms in disguise; the "
                                      f"{sound.terms}-term fit gives RMSE {sound.rmse_Pa:.4g} Pa (this one "
                                      f"{out.rmse_Pa:.4g} Pa): use {p('terms')} {sound.terms}"))
    out.seconds = time.perf_counter() - t0
    return out


def _standard_errors(residual, theta, row_var, layout, G0):
    """Standard errors of the parameters from the sandwich covariance of the weighted least squares,
    ``cov = (J^T J)^-1 J^T diag(row_var) J (J^T J)^-1`` (J: the Jacobian of the weighted residuals, by
    central differences; row_var: each row's residual variance, per case), computed from the SVD of the
    column-scaled J; for one case it is ``s^2 (J^T J)^-1``. inf for parameters with weight in the
    directions the data do not determine. Returns (errors, names of the undetermined)."""
    p = theta.size
    typical = layout.typical(G0)  # a step for parameters at zero: a millionth of their usual size
    h = 1e-6 * np.maximum(np.abs(theta), typical)
    J = np.empty((residual(theta).size, p))
    for j in range(p):
        e = np.zeros(p)
        e[j] = h[j]
        J[:, j] = (residual(theta + e) - residual(theta - e)) / (2.0 * h[j])
    norms = np.linalg.norm(J, axis=0)
    safe = np.where(norms > 0, norms, 1.0)
    try:
        U, S, Vt = np.linalg.svd(J / safe, full_matrices=False)
    except np.linalg.LinAlgError:
        return np.full(p, np.inf), layout.names(), None
    # central differences carry ~1e-10 relative noise: singular values below 1e-7 of the largest are zero
    keep = S > 1e-7 * S[0] if S.size else np.zeros(0, bool)
    inv = np.where(keep, 1.0 / np.where(keep, S, 1.0), 0.0)
    A = Vt.T * inv  # V S^-1 (kept directions)
    middle = (U * row_var[:, None]).T @ U  # U^T D U
    cov_scaled = A @ middle @ A.T
    var = np.diag(cov_scaled) / safe**2
    se = np.sqrt(np.maximum(var, 0.0))
    # a parameter with weight in a null direction (or a zero column) is undetermined
    null_weight = np.sum(Vt[~keep] ** 2, axis=0) if (~keep).any() else np.zeros(p)
    bad = (null_weight > 1e-6) | (norms == 0)
    se = np.where(bad, np.inf, se)
    names = layout.names()
    cov = None if bad.any() else cov_scaled / np.outer(safe, safe)
    return se, [names[j] for j in np.flatnonzero(bad)], cov


def _dead_or_duplicate(fit: FitResult, G0: float) -> str | None:
    """Why a multi-term Ogden-like fit has a term too many, or None: a term whose stress is negligible
    over the data (dead), or two terms with the same exponent (one term split in two)."""
    mu = np.atleast_1d(np.asarray(fit.parameters.get("mu", []), float))
    alpha = np.atleast_1d(np.asarray(fit.parameters.get("alpha", []), float))
    if mu.size < 2 or mu.size != alpha.size:
        return None
    total = max(float(np.max(np.abs(fit.predict(c.stretch, c.case)))) for c in fit.cases)
    for k in range(mu.size):
        term = Hyperelastic(fit.model, {"mu": mu[[k]], "alpha": alpha[[k]]})
        largest = max(float(np.max(np.abs(term.stress(c.stretch, c.case)))) for c in fit.cases)
        if largest <= 1e-6 * total:
            return f"term {k} is dead (its stress is under 1e-6 of the total over the data; mu.{k} = {mu[k]:.3g} Pa)"
    for i in range(mu.size):
        for j in range(i + 1, mu.size):
            if abs(alpha[i] - alpha[j]) <= 1e-3 * max(abs(alpha[i]), abs(alpha[j])):
                return (f"terms {i} and {j} share the exponent {alpha[i]:.4g} (alpha.{i} = alpha.{j}), so they are "
                        "one term split in two")
    return None


def _warnings(fit: FitResult) -> list[str]:
    out = []
    for name, v in fit.parameters.items():
        vals = v if isinstance(v, list) else [v]
        errs = fit.stderr[name] if isinstance(fit.stderr[name], list) else [fit.stderr[name]]
        for k, (x, e) in enumerate(zip(vals, errs)):
            label = f"{name}.{k}" if isinstance(v, list) else name
            if x != 0 and np.isfinite(e) and abs(e / x) > 0.5:
                out.append(f"{label} is poorly determined: standard error {abs(e / x):.0%} of its value")
    for c in fit.cases:
        grid = np.linspace(c.stretch.min(), c.stretch.max(), 400)
        with np.errstate(all="ignore"):
            d = fit.material.stress_derivative(grid, c.case)
        if np.any(~(d > 0)):
            out.append(f"the fitted {c.case} stress-stretch curve is not monotonic in the fitted range "
                       f"(it turns at stretch {grid[np.argmax(~(d > 0))]:.4g})")
    return out

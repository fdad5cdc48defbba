"""Uncertainty of a design: the spread of the harvest, the probability that the cycle stays within its
limits, and which uncertain input matters (``deg uq``).

The uncertain inputs are the config's ``[[uncertainty]]`` entries: a design parameter (dotted path or
alias) and its distribution, read in the parameter's own dimension:

    normal      sd (with units, or relative to the design value: "2 %")
    lognormal   sd (as normal; the mean is the design value)
    uniform     low, high
    triangular  low, high (the mode at the design value)
    weibull     shape, scale (in the parameter's SI unit: for ``material.breakdown.factor``, a multiple of
                the fitted breakdown field)

A sample of designs is a batch: the samples run on the batch engine as one run of many designs. Samples
outside a parameter's valid range (a negative thickness drawn from a wide normal) are counted and left
out, never run. Sensitivity: first-order and total Sobol indices (Saltelli's sampling, Jansen's
estimators, by ``scipy.stats.sobol_indices``) of the harvest and of the within-limits indicator, with
bootstrap confidence intervals.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .config import DISTRIBUTIONS, ConfigError
from .errors import ParameterError
from .design import Design
from .units import VALID_MAGNITUDES, UnitError, parse_quantity

#: ways to draw the samples
METHODS = ("random", "lhs", "sobol")
#: the percentiles reported of each output
PERCENTILES = (5, 50, 95)
#: bootstrap resamples of the Monte-Carlo standard errors of the percentiles
BOOTSTRAP = 200


@dataclass(frozen=True)
class UncertainInput:
    """One uncertain input: its dotted path, unit, design value and distribution (a frozen
    ``scipy.stats`` distribution in SI)."""

    path: str
    unit: str
    nominal: float
    distribution: str
    frozen: object
    description: str
    #: the distribution about another design value (a relative sd moves with the design): x0 -> frozen
    make: object = None
    #: the entry it belongs to (its path; a fit's inputs share their table's name): the factor of the
    #: sensitivity analysis
    factor: str = ""
    #: a fit's correlated inputs: (FitGroup, this input's index in it), else None
    group: object = None

    def ppf(self, u):
        return self.frozen.ppf(u)

    def ppf_at(self, nominal, u):
        """Inverse transform of u about design values ``nominal`` (arrays that broadcast against u)."""
        if self.make is None:
            return self.frozen.ppf(u)
        return self.make(np.asarray(nominal, float)).ppf(u)


def _value(design: Design, path: str, raw, key: str, where: str, relative_to: float | None = None) -> float:
    """A value of an entry in the parameter's dimension (SI); "x %" relative to the design value when
    ``relative_to`` is given."""
    dim = design.parameters()[path].dimension
    if isinstance(raw, str) and raw.strip().endswith("%") and relative_to is not None:
        try:
            frac = float(raw.strip()[:-1]) / 100.0
        except ValueError:
            raise ConfigError(f"{where}.{key}: {raw!r} is not a number of percent") from None
        return frac * abs(relative_to)
    try:
        return parse_quantity(raw, dim)
    except UnitError as exc:
        raise ConfigError(f"{where}.{key}: {exc}") from None


def uncertain_inputs(design: Design) -> list[UncertainInput]:
    """The design's ``[[uncertainty]]`` entries as distributions; ConfigError naming the entry and key."""
    from scipy import stats

    out = []
    seen = set()
    for k, entry in enumerate(design.config.uncertainty):
        where = f"{design.source}: uncertainty.{k}"
        if entry.distribution == "fit":
            out += _fit_inputs(design, entry.parameter, where, seen)
            continue
        try:
            path = design.resolve(entry.parameter)
        except ConfigError as exc:
            raise ConfigError(f"{where}.parameter: {exc}") from None
        if path in seen:
            raise ConfigError(f"{where}.parameter: {path} is uncertain twice; give it one entry")
        seen.add(path)
        info = design.parameters()[path]
        x0, d = info.value, entry.distribution
        make = None
        if d in ("normal", "lognormal"):
            sd = _value(design, path, entry.sd, "sd", where, relative_to=x0)
            if not (sd > 0 and np.isfinite(sd)):
                raise ConfigError(f"{where}.sd: must be positive, got {entry.sd!r}")
            relative = isinstance(entry.sd, str) and entry.sd.strip().endswith("%")
            frac = sd / abs(x0) if relative and x0 else None

            def sd_at(x, sd=sd, frac=frac):
                return sd if frac is None else frac * np.abs(x)

            if d == "normal":
                frozen, text = stats.norm(loc=x0, scale=sd), f"normal, sd {sd:.4g}"

                def make(x, sd_at=sd_at):
                    return stats.norm(loc=x, scale=sd_at(x))
            else:
                if not x0 > 0:
                    raise ConfigError(f"{where}.distribution: a lognormal input needs a positive design value, "
                                      f"{path} is {x0:g}")

                def make(x, sd_at=sd_at):
                    cv2 = (sd_at(x) / x) ** 2
                    return stats.lognorm(s=np.sqrt(np.log1p(cv2)), scale=x / np.sqrt(1.0 + cv2))

                frozen, text = make(x0), f"lognormal, sd {sd:.4g}"
        elif d in ("uniform", "triangular"):
            lo = _value(design, path, entry.low, "low", where, None)
            hi = _value(design, path, entry.high, "high", where, None)
            if not lo < hi:
                raise ConfigError(f"{where}.high: must exceed low ({lo:g}), got {hi:g}")
            for key, end in (("low", lo), ("high", hi)):  # (a bounded band wholly of valid designs: a thickness
                try:  # below 0 is a typo, not a tail to drop)
                    design.replace(**{path: float(end)})
                except ConfigError as exc:
                    raise ConfigError(f"{where}.{key}: {path} = {end:g} is not a valid design: {exc.detail}") from None
            if d == "uniform":
                frozen, text = stats.uniform(loc=lo, scale=hi - lo), f"uniform {lo:.4g} to {hi:.4g}"

                def make(x, lo=lo, hi=hi, x0=x0):  # the band moves with the design (its bounds in proportion)
                    k = x / x0 if x0 else 1.0
                    return stats.uniform(loc=lo * k, scale=(hi - lo) * k)
            else:
                if not lo <= x0 <= hi:
                    raise ConfigError(f"{where}.low: a triangular input has its mode at the design value "
                                      f"{x0:g}, which must lie in [low, high] = [{lo:g}, {hi:g}]")
                frozen = stats.triang(c=(x0 - lo) / (hi - lo), loc=lo, scale=hi - lo)
                text = f"triangular {lo:.4g} to {hi:.4g}, mode {x0:.4g}"

                def make(x, lo=lo, hi=hi, x0=x0):  # the band moves with the design, its mode at the design value
                    k = x / x0 if x0 else 1.0
                    return stats.triang(c=(x0 - lo) / (hi - lo), loc=lo * k, scale=(hi - lo) * k)
        else:  # weibull
            frozen = stats.weibull_min(c=entry.shape, scale=entry.scale)
            text = f"Weibull, shape {entry.shape:g}, scale {entry.scale:g}"

            def make(x, c=entry.shape, scale=entry.scale, x0=x0):  # its scale in proportion to the design's
                return stats.weibull_min(c=c, scale=scale * (x / x0 if x0 else 1.0))
        out.append(UncertainInput(path, info.unit, x0, d, frozen, text, make, path))
    return out


@dataclass(frozen=True)
class FitGroup:
    """The correlated inputs of a fit (``[material.fit.NAME]``, recorded by ``deg fit ... --write``): a
    multivariate normal about the design values with the recorded covariance; ``factor`` its table."""

    factor: str
    paths: tuple
    covariance: np.ndarray

    @property
    def root(self) -> np.ndarray:
        """L with L L^T = covariance (a symmetric square root: the covariance may be singular)."""
        w, v = np.linalg.eigh(self.covariance)
        return v * np.sqrt(np.clip(w, 0.0, None))


def values(inputs: list[UncertainInput], u, nominal: dict | None = None) -> dict[str, np.ndarray]:
    """The inputs at uniform points u (..., inputs): each by inverse transform, a fit's jointly (its normal
    quantiles through the covariance's root). nominal: design values (path -> arrays broadcasting against
    u[..., 0]) about which to take the distributions, else each input's own."""
    from scipy.stats import norm

    u = np.asarray(u, float)
    nominal = nominal or {}
    out = {}
    for k, x in enumerate(inputs):
        x0 = nominal.get(x.path, x.nominal)
        if x.group is None:
            out[x.path] = x.ppf_at(x0, u[..., k]) if x.path in nominal else x.ppf(u[..., k])
            continue
        g, j = x.group
        cols = [i for i, y in enumerate(inputs) if y.group is not None and y.group[0] is g]
        z = norm.ppf(u[..., cols])  # (..., members)
        out[x.path] = x0 + z @ g.root[j]
    return out


def factors(inputs: list[UncertainInput]) -> list[str]:
    """The entries, in order: each univariate input, and each fit once."""
    out = []
    for x in inputs:
        if x.factor not in out:
            out.append(x.factor)
    return out


def _fit_inputs(design: Design, parameter: str, where: str, seen: set) -> list[UncertainInput]:
    """The inputs of ``parameter = "material.fit"`` (every recorded fit) or ``"material.fit.NAME"`` (one)."""
    from scipy import stats

    recorded = design.config.material.fit or {}
    if parameter == "material.fit":
        names = list(recorded)
    elif parameter.startswith("material.fit."):
        names = [parameter.removeprefix("material.fit.")]
    else:
        raise ConfigError(f"{where}.parameter: a 'fit' distribution is of material.fit (every fit the config "
                          f"records) or material.fit.NAME, got {parameter!r}")
    if not recorded or any(n not in recorded for n in names):
        have = ", ".join(f"material.fit.{n}" for n in recorded) or "none"
        raise ConfigError(f"{where}.parameter: {parameter} records no covariance (recorded: {have}); write one "
                          "with a fit written into the config (deg fit)")
    out = []
    params = design.parameters()
    for name in names:
        rec = recorded[name]
        paths = tuple(design.resolve(p) if p in params or p in design.aliases() else p for p in rec.parameters)
        for p in paths:
            if p not in params:
                raise ConfigError(f"{where}: material.fit.{name}.parameters: {p} is not a parameter of this "
                                  "design (the fit was of another model?)")
            if p in seen:
                raise ConfigError(f"{where}: {p} is uncertain twice (material.fit.{name} and another entry)")
            seen.add(p)
        group = FitGroup(f"material.fit.{name}", paths, np.asarray(rec.covariance, float))
        for j, p in enumerate(paths):
            sd = float(np.sqrt(max(group.covariance[j, j], 0.0)))
            x0 = params[p].value
            out.append(UncertainInput(p, params[p].unit, x0, "fit", stats.norm(loc=x0, scale=max(sd, 1e-300)),
                                      f"fit (material.fit.{name}), sd {sd:.4g}, correlated", None,
                                      group.factor, (group, j)))
    return out


def draw(inputs: list[UncertainInput], n: int, method: str = "lhs", seed: int = 0) -> dict[str, np.ndarray]:
    """n samples of every input (dotted path -> values, SI), by inverse transform of uniform points drawn by
    ``method`` (random, lhs or sobol), reproducible by ``seed``."""
    from scipy.stats import qmc

    if method not in METHODS:
        raise ParameterError(lambda p: f"{p('method')}: {method!r} is not one of {', '.join(METHODS)}")
    d = len(inputs)
    if method == "lhs":
        u = qmc.LatinHypercube(d=d, seed=seed).random(n)
    elif method == "sobol":
        import warnings

        with warnings.catch_warnings():  # off a power of 2: said by the caller in deg's words
            warnings.simplefilter("ignore", UserWarning)
            u = qmc.Sobol(d=d, scramble=True, seed=seed).random(n)
    else:
        u = np.random.default_rng(seed).random((n, d))
    return values(inputs, u)


def _valid(design: Design, samples: dict[str, np.ndarray]) -> np.ndarray:
    """Per sample, whether every drawn value is a valid value of its parameter: finite, of the design
    value's sign, within its dimension's valid magnitudes (what a config with that value would accept)."""
    params = design.parameters()
    n = len(next(iter(samples.values())))
    ok = np.ones(n, bool)
    coefficients = "material.breakdown.coefficients."
    for path, x in samples.items():
        info = params[path]
        if path.startswith(coefficients):  # any sign: the law as a whole is checked below
            ok &= np.isfinite(x) & (np.abs(x) <= 1e30)
            continue
        lo, hi = VALID_MAGNITUDES[info.dimension]
        # a valid magnitude (or zero, as a config accepts), of the design value's sign (a design value of zero,
        # such as min_stress = 0, fixes none)
        sign_ok = np.sign(x) == np.sign(info.value) if info.value != 0 else np.ones(n, bool)
        ok &= np.isfinite(x) & sign_ok & ((x == 0) | ((np.abs(x) >= lo) & (np.abs(x) <= hi)))
        if path == "material.breakdown.factor":
            ok &= (x >= 1e-3) & (x <= 1e3)
    if any(p.startswith(coefficients) for p in samples):
        # a breakdown law that is a valid field over the stretches the cycle visits (config.VALID_FIELD)
        from .config import VALID_FIELD
        from .core.kinematics import loading

        b = design.config.material.breakdown
        c = np.stack([np.broadcast_to(samples.get(f"{coefficients}{k}", params[f"{coefficients}{k}"].value), (n,))
                      for k in range(len(b.coefficients))], axis=-1)
        lam_lo = np.broadcast_to(samples.get("cycle.lambda_min", params["cycle.lambda_min"].value), (n,))
        lam_hi = np.broadcast_to(samples.get("cycle.lambda_m", params["cycle.lambda_m"].value), (n,))
        lam = lam_lo + (lam_hi - lam_lo) * np.linspace(0.0, 1.0, 64)[:, None]
        mode = loading(design.loading, params["cycle.transverse_stretch"].value
                       if "cycle.transverse_stretch" in params else None)
        u = np.sqrt(lam * mode.uncharged_transverse(lam)) * np.ones_like(lam)
        eb = np.zeros_like(u)
        for k in range(c.shape[-1]):
            eb = eb * u + c[:, k]
        factor = np.broadcast_to(samples.get("material.breakdown.factor", b.factor), (n,))
        eb = eb * b.scale_to_V_per_m * factor
        ok &= np.all((eb >= VALID_FIELD[0]) & (eb <= VALID_FIELD[1]), axis=0)
    # the cycle's own order: lambda_m above lambda_min
    vals = {k: samples.get(k, params[k].value) for k in ("cycle.lambda_m", "cycle.lambda_min") if k in params}
    if len(vals) == 2:
        ok &= np.asarray(vals["cycle.lambda_m"]) > np.asarray(vals["cycle.lambda_min"])
    return ok


def _run(design: Design, samples: dict[str, np.ndarray], chunk: int | None = None) -> dict[str, np.ndarray]:
    """The summary columns of every sample (the batch engine, in chunks) and its first violated limit."""
    from .core.batch import chunking, summarise
    from .core.cycles import run_cycle
    from .core.verdict import verdict

    n = len(next(iter(samples.values()))) if samples else 1
    chunk, _ = chunking(design.runs_in_time, chunk, None)
    parts = []
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        over = {k: v[start:stop] for k, v in samples.items()}
        membrane, spec = design.batch(stop - start, over)
        result = run_cycle(membrane, spec, design.shape)
        cols = summarise(result)
        cols["first_violated"] = verdict(result).first_violated()
        parts.append(cols)
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


@dataclass
class Statistics:
    """The spread of one output over the valid samples."""

    mean: float
    sd: float
    percentiles: dict[int, float]
    mean_stderr: float
    sd_stderr: float
    percentile_stderr: dict[int, float]

    def as_dict(self) -> dict:
        out = {"mean": self.mean, "sd": self.sd, "mean_stderr": self.mean_stderr, "sd_stderr": self.sd_stderr}
        for p in PERCENTILES:
            out[f"p{p:02d}"] = self.percentiles[p]
            out[f"p{p:02d}_stderr"] = self.percentile_stderr[p]
        return out


def statistics(x: np.ndarray, seed: int = 0) -> Statistics:
    """Mean, sd and percentiles of x, with their Monte-Carlo standard errors (the mean's sd / sqrt(n); the
    sd's and the percentiles' by a bootstrap of ``BOOTSTRAP`` resamples, seeded)."""
    x = np.asarray(x, float)
    n = x.size
    if n == 0:
        nan = float("nan")
        return Statistics(nan, nan, {p: nan for p in PERCENTILES}, nan, nan, {p: nan for p in PERCENTILES})
    mean, sd = float(np.mean(x)), float(np.std(x, ddof=1)) if n > 1 else 0.0
    pct = {p: float(np.percentile(x, p)) for p in PERCENTILES}
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(BOOTSTRAP, n)) if n * BOOTSTRAP <= 5e7 else rng.integers(0, n, (20, n))
    boot = x[idx]
    sd_b = np.std(boot, axis=1, ddof=1) if n > 1 else np.zeros(len(idx))
    pct_b = np.percentile(boot, PERCENTILES, axis=1)
    return Statistics(mean, sd, pct, sd / np.sqrt(n) if n > 1 else 0.0, float(np.std(sd_b)),
                      {p: float(np.std(pct_b[k])) for k, p in enumerate(PERCENTILES)})


@dataclass
class Sensitivity:
    """Sobol indices of one output: per input path, the first-order and total index and their 95 %
    bootstrap confidence intervals."""

    first_order: dict[str, float]
    total: dict[str, float]
    first_order_interval: dict[str, tuple[float, float]]
    total_interval: dict[str, tuple[float, float]]

    def as_dict(self) -> dict:
        return {p: {"first_order": self.first_order[p], "total": self.total[p],
                    "first_order_interval": list(self.first_order_interval[p]),
                    "total_interval": list(self.total_interval[p])} for p in self.first_order}


@dataclass
class UQResult:
    """What ``deg uq`` computed: the inputs, the samples and their results, the spread of the harvest (and
    of power and efficiency in time), the probability of staying within all limits, how often each limit
    is the first one violated, the invalid samples, and the Sobol indices when asked for."""

    design: Design
    inputs: list[UncertainInput]
    method: str
    seed: int
    samples: dict[str, np.ndarray]  # every drawn sample (SI)
    valid: np.ndarray  # which were run
    columns: dict[str, np.ndarray]  # the results of the valid ones
    nominal: dict  # the design itself: its summary columns
    outputs: dict[str, Statistics]
    probability_within_limits: float
    probability_stderr: float
    violations: dict[str, int]
    sensitivity: dict[str, Sensitivity] = field(default_factory=dict)
    sensitivity_samples: int = 0
    seconds: float = 0.0

    @property
    def size(self) -> int:
        return int(self.valid.size)

    @property
    def factors(self) -> list[str]:
        """The entries the sensitivity indices are of, in order: each univariate input, and each fit once."""
        return factors(self.inputs)

    @property
    def invalid_samples(self) -> int:
        return int(np.count_nonzero(~self.valid))

    def to_dict(self, figures: list[str] | None = None) -> dict:
        """The JSON document of ``deg uq --json`` (SI units; null = undefined)."""
        from .present.report import uq_document

        return uq_document(self, figures)

    def to_pandas(self):
        """The valid samples (one row each: the drawn inputs, then their results)."""
        import pandas as pd

        data = {k: v[self.valid] for k, v in self.samples.items()}
        data.update({k: v for k, v in self.columns.items() if k not in data})
        return pd.DataFrame(data)


#: the outputs whose spread is reported, with their column (cycles in time add power and efficiency)
OUTPUTS = {"harvested_J": "energy_J.harvested", "power_W": "power_W", "efficiency": "efficiency"}


def run_uq(design: Design, samples: int = 1000, method: str = "lhs", seed: int = 0, sensitivity: bool = False,
           sensitivity_samples: int | None = None, progress=None) -> UQResult:
    """Propagate the design's ``[[uncertainty]]`` through its cycle: see :class:`UQResult`.
    sensitivity_samples: the base sample of the Sobol indices (a power of 2; default the power of 2 nearest
    ``samples``, at least 256): it runs ``base * (inputs + 2)`` designs."""
    t0 = time.perf_counter()
    inputs = uncertain_inputs(design)
    if not inputs:
        raise ConfigError(f"{design.source}: no [[uncertainty]] entries; give at least one (see docs/uq.md)")
    from .sweeps import check_seed

    check_seed(seed)
    if not 2 <= samples <= 10**7:  # (one sample has no spread: its statistics would claim a certainty)
        raise ParameterError(lambda p: f"{p('samples')}: need 2 to 10000000, got {samples}")
    drawn = draw(inputs, samples, method, seed)
    valid = _valid(design, drawn)
    cols = _run(design, {k: v[valid] for k, v in drawn.items()}) if valid.any() else {}
    nominal = {k: v[0] for k, v in _run(design, {}).items()}
    outputs = {}
    for name, column in OUTPUTS.items():
        if column in cols:
            x = cols[column]
            outputs[name] = statistics(x[np.isfinite(x)], seed)
    ok = cols.get("within_limits", np.zeros(0, bool))
    m = ok.size
    p = float(np.mean(ok)) if m else float("nan")
    first = cols.get("first_violated", np.zeros(0, object))
    names, counts = np.unique(first[first != ""], return_counts=True) if m else ([], [])
    result = UQResult(design, inputs, method, seed, drawn, valid, cols, nominal, outputs, p,
                      float(np.sqrt(p * (1 - p) / m)) if m else float("nan"),
                      {str(k): int(c) for k, c in zip(names, counts)})
    if sensitivity:
        base = max(256, 1 << max(0, round(np.log2(samples)))) if sensitivity_samples is None else sensitivity_samples
        result.sensitivity, result.sensitivity_samples = sobol(design, inputs, base, seed)
    result.seconds = time.perf_counter() - t0
    return result


def sobol(design: Design, inputs: list[UncertainInput], base: int, seed: int = 0) -> tuple[dict, int]:
    """First-order and total Sobol indices of the harvest and of the within-limits indicator, with 95 %
    percentile-bootstrap intervals. Saltelli's sampling (matrices A, B and A with column i from B, from one
    scrambled Sobol sequence), all ``base * (inputs + 2)`` designs run as one batch; the estimators are
    ``scipy.stats.sobol_indices``' (Saltelli 2010 first order, Jansen total) on those evaluations. An
    invalid sample counts as harvesting nothing and violating its limits."""
    from scipy.stats import qmc, sobol_indices

    if base < 2 or base & (base - 1):
        raise ParameterError(lambda p: f"{p('sensitivity_samples')}: the base sample must be a power of 2, got {base}")
    names = factors(inputs)  # a fit's correlated inputs are one factor
    d, m = len(names), len(inputs)
    member = np.array([names.index(x.factor) for x in inputs])
    u = qmc.Sobol(d=2 * m, scramble=True, seed=seed).random(base)
    uA, uB = u[:, :m], u[:, m:]
    uAB = [np.where(member == i, uB, uA) for i in range(d)]  # A with factor i's columns from B
    U = np.concatenate([uA, uB, *uAB], axis=0)  # (n (d + 2), inputs)
    over = values(inputs, U)
    ok = _valid(design, over)
    f = np.zeros((2, U.shape[0]))
    if ok.any():
        cols = _run(design, {p: v[ok] for p, v in over.items()})
        f[0, ok] = np.where(np.isfinite(cols["energy_J.harvested"]), cols["energy_J.harvested"], 0.0)
        f[1, ok] = cols["within_limits"]
    n = base
    f_A, f_B = f[:, :n], f[:, n:2 * n]
    f_AB = np.stack([f[:, (2 + i) * n:(3 + i) * n] for i in range(d)])  # (d, outputs, n)

    def indices(j):
        r = sobol_indices(func={"f_A": f_A[:, j], "f_B": f_B[:, j], "f_AB": f_AB[:, :, j]}, n=n)
        return np.atleast_2d(r.first_order), np.atleast_2d(r.total_order)  # (outputs, d)

    with np.errstate(all="ignore"):  # a constant output (always within limits) has no variance to share
        first, total = indices(np.arange(n))
        rng = np.random.default_rng(seed)
        boot = [indices(rng.integers(0, n, n)) for _ in range(BOOTSTRAP)]
    bf, bt = np.array([b[0] for b in boot]), np.array([b[1] for b in boot])
    lo_f, hi_f = np.nanpercentile(bf, [2.5, 97.5], axis=0)
    lo_t, hi_t = np.nanpercentile(bt, [2.5, 97.5], axis=0)
    out = {}
    for row, name in enumerate(("harvested_J", "within_limits")):
        out[name] = Sensitivity({p: float(first[row, k]) for k, p in enumerate(names)},
                                {p: float(total[row, k]) for k, p in enumerate(names)},
                                {p: (float(lo_f[row, k]), float(hi_f[row, k])) for k, p in enumerate(names)},
                                {p: (float(lo_t[row, k]), float(hi_t[row, k])) for k, p in enumerate(names)})
    return out, base


class Reliability:
    """The probability that designs stay within their limits, estimated with common random numbers: the
    same ``samples`` uniform points (drawn once, LHS, seeded) for every design asked about, each input's
    distribution taken about that design's own values (a relative sd moves with the design), so that the
    estimate changes smoothly from one design to the next. ``deg optimize --reliability``."""

    def __init__(self, design: Design, samples: int = 1000, seed: int = 0):
        from scipy.stats import qmc

        self.design = design
        self.inputs = uncertain_inputs(design)
        if not self.inputs:
            raise ParameterError(lambda p: f"{p('reliability')}: {design.source} has no [[uncertainty]] entries to draw from")
        if not 10 <= samples <= 10**6:
            raise ParameterError(lambda p: f"{p('reliability_samples')}: need 10 to 1000000, got {samples}")
        self.samples = samples
        self.u = qmc.LatinHypercube(d=len(self.inputs), seed=seed).random(samples)  # (M, inputs)

    def probability(self, overrides: dict[str, np.ndarray]) -> np.ndarray:
        """P(within limits) of S designs (overrides: path -> (S,) values of the varied parameters), over their
        valid samples (0 where none is)."""
        S = len(next(iter(overrides.values())))
        M = self.samples
        cols = {k: np.repeat(np.asarray(v, float), M) for k, v in overrides.items()}  # (S M,), design-major
        nominal = {x.path: (np.asarray(overrides[x.path], float) * np.ones(S))[:, None] for x in self.inputs
                   if x.path in overrides}
        drawn = values(self.inputs, np.broadcast_to(self.u[None], (S,) + self.u.shape), nominal)
        for p, v in drawn.items():
            cols[p] = np.broadcast_to(v, (S, M)).reshape(S * M)
        ok = _valid(self.design, cols)
        within = np.zeros(S * M, bool)
        if ok.any():
            within[ok] = _run(self.design, {p: v[ok] for p, v in cols.items()})["within_limits"].astype(bool)
        # over the valid samples, as deg uq counts it (a sample outside a parameter's range is no design)
        valid = ok.reshape(S, M).sum(axis=1)
        return np.where(valid > 0, within.reshape(S, M).sum(axis=1) / np.maximum(valid, 1), 0.0)

"""Design optimisation: the most energy per cycle over chosen parameters, within every limit and the
required margins, on the batch engine.

A problem is a design, the parameters to vary (each with bounds), an objective and margins:

- the objective: ``harvested`` [J], ``per_volume`` [J/m^3] or ``per_mass`` [J/g] per cycle, ``power`` [W]
  or ``efficiency`` [-] of a cycle run at a frequency;
- a margin tightens a limit of the design itself, so that the cycle is run (and its relaxation follows
  the boundaries) with it: ``breakdown=R`` runs with breakdown safety S * R, ``tension=P`` with the loss of
  tension at s_min + P, ``rupture=R`` with the rupture stretch divided by R. The one verdict
  (``core.verdict``) then decides feasibility, as everywhere else.

The search is ``scipy.optimize.differential_evolution`` over the box (scaled to the unit cube), every
generation evaluated as one batch (``vectorized=True``), then a bounded compass search, again a batch per
round; a design outside the limits scores worse than any design inside them, graded by how far outside
it is. Last, SLSQP with every limit's slack as a constraint follows the limits that bind (where they
curve across the axes the compass search stalls short of the optimum), and the compass search closes in
from there.
Deterministic for a given seed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError, ParameterError, worded
from .design import Design
from .sweeps import Axis, check_axes, check_seed, default_range, parse_value
from .units import UnitError, parse_quantity

#: objective name -> (description, unit, CycleResult attribute)
OBJECTIVES = {
    "harvested": ("energy per cycle", "J", "harvested_J"),
    "per_volume": ("energy per cycle per reference volume", "J/m^3", "harvested_J_per_m3"),
    "per_mass": ("energy per cycle per mass", "J/g", "harvested_J_per_g"),
    "power": ("average power at the cycle's frequency", "W", "power_W"),
    "efficiency": ("net electrical out / net mechanical in", "-", "efficiency"),
}

#: margin name -> (dimension of its value, what it does)
MARGINS = {
    "breakdown": ("dimensionless", "E <= E_B / (S * R): the breakdown safety multiplied by R >= 1"),
    "tension": ("pressure", "s >= s_min + P: the loss-of-tension stress raised by P >= 0"),
    "rupture": ("dimensionless", "stretch <= rupture_stretch / R, R >= 1"),
}

#: the config value a margin changes
MARGIN_KEYS = {"breakdown": "cycle.breakdown_safety", "tension": "cycle.min_stress",
               "rupture": "material.rupture_stretch"}

#: the score of a design outside the limits, before its deficit is added (feasible scores are -objective
#: / scale, of order -1)
_OUTSIDE = 1e3
#: the verdict's tolerance during the search: much stricter than the verdict's own (1e-9), so that an
#: optimum on a boundary stays within the limits when its config is written and read back
SEARCH_TOLERANCE = 1e-12
#: slack under which a limit counts as binding at the optimum
BINDING_SLACK = 1e-6
#: two optima of one objective within this (relative), this far apart in the unit box of the varied
#: parameters: the optimum is a family, not a point
FLAT_RTOL = 1e-6
FLAT_DISTANCE = 0.02


@dataclass(frozen=True)
class Variable:
    """A varied parameter: dotted path, bounds (SI), SI unit and dimension."""

    path: str
    lower: float
    upper: float
    unit: str = ""
    dimension: str = "dimensionless"


@dataclass(frozen=True)
class Margin:
    """A required margin on a limit: its value (a ratio, or a stress [Pa] for tension)."""

    limit: str
    value: float

    def describe(self) -> str:
        return f"{self.limit} {self.value_text()}"

    def value_text(self) -> str:
        return f"{self.value / 1e3:g} kPa" if self.limit == "tension" else f"{self.value:g}"


def split_range(text: str, parameter: str, name: str):
    lo, sep, hi = text.partition("..")
    if not sep or not lo.strip() or not hi.strip():
        raise ParameterError(lambda p: f"{p(parameter)}: {name}={text!r}: give a range LOW..HIGH (e.g. lambda_m=1.5..5, "
                             "\"L3=0.2 mm..2 mm\")")
    return lo.strip(), hi.strip()


def parse_variables(design: Design, specs, parameter: str = "vary") -> list[Variable]:
    """The varied parameters of ``specs`` (see :func:`parse_variable`), a default range taken with the others
    known: the priming voltage's default covers the operating window over the others' whole box."""
    specs = [specs] if isinstance(specs, (str, tuple)) else list(specs)
    first = [parse_variable(design, s, parameter) for s in specs]
    defaults = [s for s in specs if _without_bounds(s)]
    if not defaults or len(specs) < 2:
        return first
    out = []
    for spec, v in zip(specs, first):
        if _without_bounds(spec) and v.path == "cycle.phi_in":
            others = [(o.path, o.lower, o.upper) for o in first if o.path != v.path]
            lo, hi = default_range(design, v.path, others)
            v = Variable(v.path, float(lo), float(hi), v.unit, v.dimension)
        out.append(v)
    return out


def _without_bounds(spec) -> bool:
    if isinstance(spec, str):
        return "=" not in spec
    return len(spec) < 3 or spec[1] is None or spec[2] is None


def parse_variable(design: Design, spec, parameter: str = "vary") -> Variable:
    """A varied parameter from ``"phi_in"`` (the sweep's default range), ``"lambda_m=1.5..5"``,
    ``"L3=0.2 mm..2 mm"`` or a tuple (name, low, high) with numbers (SI) or strings with units."""
    if isinstance(spec, str):
        name, eq, rng = spec.partition("=")
        name = name.strip()
        bounds = split_range(rng, parameter, name) if eq else (None, None)
    else:
        name, *bounds = spec
        bounds = (list(bounds) + [None, None])[:2]
    if not name:
        raise ParameterError(lambda p: f"{p(parameter)}: {spec!r}: no parameter named")
    try:
        path = design.resolve(name)
    except ConfigError as exc:
        raise ParameterError(lambda p, exc=exc: f"{p(parameter)}: {worded(exc, p)}") from None
    design.check_used(path, parameter)
    info = design.parameters()[path]
    lo, hi = default_range(design, path) if None in bounds else (None, None)
    if bounds[0] is not None:
        lo = parse_value(design, path, bounds[0], parameter)
    if bounds[1] is not None:
        hi = parse_value(design, path, bounds[1], parameter)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ParameterError(lambda p: f"{p(parameter)}: {path}: the bounds must be finite, got {lo:g}..{hi:g}")
    if not lo < hi:
        raise ParameterError(lambda p: f"{p(parameter)}: {path}: the lower bound must be below the upper, got "
                             f"{lo:g}..{hi:g} {info.unit}".rstrip())
    return Variable(path, float(lo), float(hi), info.unit, info.dimension)


def parse_margin(spec, parameter: str = "margins") -> Margin:
    """A margin from ``"breakdown=1.2"``, ``"tension=2 kPa"`` or a tuple (limit, value)."""
    if isinstance(spec, str):
        limit, eq, value = spec.partition("=")
        if not eq or not value.strip():
            raise ParameterError(lambda p: f"{p(parameter)}: {spec!r}: give LIMIT=VALUE (e.g. breakdown=1.2, tension=2kPa)")
    else:
        limit, value = spec
    limit = str(limit).strip()
    if limit not in MARGINS:
        raise ParameterError(lambda p: f"{p(parameter)}: {limit!r} is not a limit with a margin (limits: {', '.join(MARGINS)})")
    dim = MARGINS[limit][0]
    try:
        v = parse_quantity(value.strip() if isinstance(value, str) else value, dim)
    except UnitError as exc:
        raise ParameterError(lambda p, exc=exc: f"{p(parameter)}: {limit}: {exc}") from None
    if not math.isfinite(v) or (dim == "dimensionless" and v < 1) or (dim == "pressure" and v < 0):
        need = "a ratio of at least 1" if dim == "dimensionless" else "a stress of at least 0"
        raise ParameterError(lambda p: f"{p(parameter)}: {limit}: need {need}, got {value!r}")
    return Margin(limit, float(v))


def parse_margins(specs, parameter: str = "margins") -> list[Margin]:
    """Margins from specs (:func:`parse_margin`), each limit once (two margins on one limit would build into it
    twice: breakdown=1.2 and breakdown=1.3 would require 1.56)."""
    margins = [parse_margin(m, parameter) for m in specs]
    seen = set()
    for m in margins:
        if m.limit in seen:
            raise ParameterError(lambda p, limit=m.limit: f"{p(parameter)}: {limit} is given twice; give one margin "
                                 "per limit")
        seen.add(m.limit)
    return margins


def with_margins(design: Design, margins: list[Margin], parameter: str = "margins") -> Design:
    """The design with each margin built into its limits (see the module's docstring)."""
    cyc, mat = design.config.cycle, design.config.material
    changes = {}
    for m in margins:
        if m.limit == "breakdown":
            changes["cycle.breakdown_safety"] = changes.get("cycle.breakdown_safety", cyc.breakdown_safety) * m.value
        elif m.limit == "tension":
            changes["cycle.min_stress"] = changes.get("cycle.min_stress", cyc.min_stress) + m.value
        elif m.limit == "rupture":
            if mat.rupture_stretch is None:
                raise ParameterError(lambda p: f"{p(parameter)}: rupture: the material gives no rupture_stretch to keep a "
                                     "margin from")
            changes["material.rupture_stretch"] = changes.get("material.rupture_stretch", mat.rupture_stretch) / m.value
    if not changes:
        return design
    try:
        return design.replace(**changes)
    except ConfigError as exc:
        raise ParameterError(lambda p, exc=exc: f"{p(parameter)}: {worded(exc.detail, p)}") from None


@dataclass
class Problem:
    """Maximise an objective over a box of parameters of a design, within its limits."""

    design: Design  # with the margins built in
    variables: list[Variable]
    objective: str = "harvested"
    margins: list[Margin] = field(default_factory=list)
    evaluations: int = 0
    #: the least probability of staying within limits a design must have (its [[uncertainty]] drawn with
    #: common random numbers, ``uncertainty.Reliability``), or None
    reliability: float | None = None
    reliability_samples: int = 1000
    reliability_seed: int = 0

    def __post_init__(self):
        self._reliability = None
        if self.reliability is not None:
            if not 0.0 < self.reliability < 1.0:
                raise ParameterError(lambda p: f"{p('reliability')}: a probability between 0 and 1, got {self.reliability:g}")
            from .uncertainty import Reliability

            self._reliability = Reliability(self.design, self.reliability_samples, self.reliability_seed)
        if self.objective not in OBJECTIVES:
            raise ParameterError(lambda p: f"{p('objective')}: {self.objective!r} is not one of {', '.join(OBJECTIVES)}")
        if not self.variables:
            raise ParameterError(lambda p: f"{p('vary')}: give at least one parameter to vary")
        paths = [v.path for v in self.variables]
        dup = next((p for p in paths if paths.count(p) > 1), None)
        if dup:
            raise ParameterError(lambda p: f"{p('vary')}: {dup} is given twice")
        for m in self.margins:
            if MARGIN_KEYS[m.limit] in paths:
                raise ParameterError(lambda p: f"{p('margins')}: {m.limit}: {MARGIN_KEYS[m.limit]} is also varied, "
                                     "which would override the margin; vary it from the margin's value up instead")
        if self.objective == "per_mass" and self.design.config.material.density is None:
            raise ParameterError(lambda p: f"{p('objective')} per_mass: the config gives no material.density")
        if self.objective == "power" and self.design.config.cycle.timing is None:
            raise ParameterError(lambda p: f"{p('objective')} power: the config gives no [cycle.timing] (a frequency)")
        if self.objective == "efficiency" and self.design.config.cycle.timing is None:
            raise ParameterError(lambda p: f"{p('objective')} efficiency: the config gives no [cycle.timing] (a "
                                 "frequency; an elastic cycle loses nothing, so every design's efficiency is 1)")
        axes = [Axis(v.path, np.array([v.lower, v.upper])) for v in self.variables]
        check_axes(self.design, axes, what=lambda p: f"the {p('vary')} bounds")
        self.lower = np.array([v.lower for v in self.variables])
        self.upper = np.array([v.upper for v in self.variables])

    def to_physical(self, U):
        """Unit-cube points (S, d) -> parameter values (S, d)."""
        return self.lower + np.clip(U, 0.0, 1.0) * (self.upper - self.lower)

    def evaluate(self, X, slacks: bool = False):
        """Designs at parameter values X (S, d): (result, objective (S,), within limits (S,), deficit (S,):
        how far the worst violated limit is past its boundary, 0 within limits), and with ``slacks`` every
        check's least slack (ratio - 1; (S, checks), held within +-10)."""
        from .core.cycles import run_cycle
        from .core.verdict import verdict

        X = np.atleast_2d(np.asarray(X, float))
        overrides = {v.path: X[:, k] for k, v in enumerate(self.variables)}
        membrane, spec = self.design.batch(X.shape[0], overrides)
        with np.errstate(all="ignore"):
            result = run_cycle(membrane, spec, self.design.shape)
            v = verdict(result, tolerance=SEARCH_TOLERANCE)
        deficit = np.zeros(X.shape[0])
        for c in v.checks:
            deficit = np.where(c.bad, np.maximum(deficit, np.minimum(-c.slack, 1e6)), deficit)
        obj = np.asarray(getattr(result, OBJECTIVES[self.objective][2]), float) * np.ones(X.shape[0])
        ok = v.within_limits & np.isfinite(obj)
        self.evaluations += X.shape[0]
        if self._reliability is not None:  # the designs that pass must also stay within limits often enough
            p = np.zeros(X.shape[0])
            if ok.any():
                p[ok] = self._reliability.probability({k: x[ok] for k, x in overrides.items()})
                self.evaluations += int(ok.sum()) * self._reliability.samples
            short = ok & (p < self.reliability)
            deficit = np.where(short, self.reliability - p, deficit)
            ok = ok & ~short
            self.last_probability = p
        out = result, obj, ok, np.where(np.isfinite(deficit), deficit, 1e6)
        if slacks:
            S = np.stack([np.broadcast_to(c.slack, (X.shape[0],)) for c in v.checks], axis=1)
            out += (np.clip(np.nan_to_num(S, nan=-10.0), -10.0, 10.0),)
        return out

    def score(self, U, scale: float):
        """What the search minimises, at unit-cube points U (S, d)."""
        _, obj, ok, deficit = self.evaluate(self.to_physical(U))
        return np.where(ok, -obj / scale, _OUTSIDE * (1.0 + deficit))


@dataclass(frozen=True)
class Optimum:
    """The result of :func:`optimize`.

    best: each varied parameter's value at the optimum (SI), by dotted path; design: the optimised
    design (margins built in); run: its :class:`~degcli.runs.CycleRun`; feasible: some design met every
    limit and margin (otherwise best is the design closest to it); binding: the limits, margins and
    bounds that bind at the optimum.
    """

    problem: Problem
    best: dict
    objective: float
    feasible: bool
    design: Design
    run: object
    binding: list
    evaluations: int
    seconds: float
    generations: int
    #: with a required reliability: the optimum's probability of staying within limits (its samples)
    probability_within_limits: float | None = None
    #: another design of the same objective (to FLAT_RTOL) far from ``best``: the optimum is not unique
    alternative: dict | None = None
    #: the config it was written to (``api.optimize(write=...)``), and that file's backup
    written: object = None
    backup: object = None

    @property
    def unique(self) -> bool:
        """Whether a second search from another seed found the same design (None-free: not checked in time)."""
        return self.alternative is None

    @property
    def objective_name(self) -> str:
        return self.problem.objective

    @property
    def objective_unit(self) -> str:
        return OBJECTIVES[self.problem.objective][1]

    @property
    def objective_per_cycle(self) -> bool:
        """The objective is an energy per cycle (not a power or an efficiency)."""
        return OBJECTIVES[self.problem.objective][0].startswith("energy per cycle")

    @property
    def fraction_of_envelope(self) -> float:
        return float(self.run.result.fraction_of_envelope[0])

    def write(self, path) -> tuple:
        """Save the optimised config at path: the varied values (every digit, so that an optimum on a boundary
        reads back within the limits) and the margins built into the limits, comments kept, an existing file
        backed up first. Returns (backup or None, created). Refused (ParameterError) for an optimum that is
        not within the limits or not unique."""
        from pathlib import Path

        from .config_write import set_path, write_config
        from .fit.toml_block import written_value

        path = Path(path)
        if not self.feasible:
            raise ParameterError(lambda p: f"{p('write')}: nothing written to {path} (no feasible design)")
        if not self.unique:
            raise ParameterError(lambda p: f"{p('write')}: nothing written to {path}: the optimum is not unique "
                                 "(another design converts the same); fix one of the varied parameters and optimise "
                                 "again")
        d = self.design
        params = d.parameters()
        updates = dict(self.best)
        tightened = d.values()
        for m in self.problem.margins:
            updates.setdefault(MARGIN_KEYS[m.limit], tightened[MARGIN_KEYS[m.limit]])
        src = Path(d.source.split(" (with ")[0])
        original = src.read_text(encoding="utf-8") if src.is_file() else None

        def edit(doc):
            for key, value in updates.items():
                set_path(doc, key, written_value(value, params[key].dimension, digits=17))
            if d.shape != "seed" or "shape" in doc.get("cycle", {}):
                set_path(doc, "cycle.shape", d.shape)

        try:
            return write_config(path, edit, base_text=original)
        except OSError as exc:
            raise ParameterError(lambda p, exc=exc: f"{p('write')}: cannot write {path} ({exc.strerror or exc})") from None

    def to_dict(self) -> dict:
        """The JSON document of ``deg optimize --json``."""
        from .present.report import json_value

        doc = self.run.to_dict()
        return {
            "config": self.design.name,
            "shape": self.design.shape,
            "objective_name": self.objective_name,
            "objective_unit": self.objective_unit,
            "objective": json_value(self.objective),
            "best": {k: json_value(v) for k, v in self.best.items()},
            "bounds": {v.path: [v.lower, v.upper] for v in self.problem.variables},
            "margins": {m.limit: m.value for m in self.problem.margins},
            "energy_J": doc["energy_J"],
            "envelope_J": doc["envelope_J"],
            "fraction_of_envelope": doc["fraction_of_envelope"],
            "within_limits": bool(self.feasible and doc["within_limits"]),
            "violations": doc["violations"],
            "violation_details": doc["violation_details"],
            "binding": self.binding,
            "unique": self.unique,
            "alternative": None if self.alternative is None else {k: json_value(v) for k, v in self.alternative.items()},
            **({"reliability": {"required": self.problem.reliability,
                                "probability_within_limits": json_value(self.probability_within_limits),
                                "samples": self.problem.reliability_samples}}
               if self.problem.reliability is not None else {}),
            "evaluations": self.evaluations,
            "generations": self.generations,
            "seconds": self.seconds,
            "written": None if self.written is None else str(self.written),
        }


def _binding(problem: Problem, result, u) -> list[str]:
    """What binds at the optimum: limits (and margins) with no slack left, bounds the optimum sits on."""
    from .core.verdict import verdict

    least: dict[str, float] = {}
    for c in verdict(result, tolerance=SEARCH_TOLERANCE).checks:
        least[c.limit] = min(least.get(c.limit, np.inf), float(c.slack[0]))
    margins = {m.limit: m for m in problem.margins}
    out = []
    for limit, slack in least.items():
        if slack <= BINDING_SLACK:
            out.append(f"{limit} (margin {margins[limit].value_text()})" if limit in margins else limit)
    for v, x in zip(problem.variables, u):
        if x <= 1e-9:
            out.append(f"{v.path} at its lower bound")
        elif x >= 1 - 1e-9:
            out.append(f"{v.path} at its upper bound")
    return out


def optimize(problem: Problem, seed: int = 0, popsize: int = 20, maxiter: int = 300, x0=None,
             progress=None) -> Optimum:
    """Maximise the problem's objective: differential evolution over the unit cube (each generation one
    batch), then a bounded compass search from its best point (each round one batch), then, for two or
    more parameters, SLSQP along the binding limits (:func:`_refine`) and the compass search again.

    x0: a starting point (parameter values, SI), e.g. the previous optimum of a Pareto trace;
    progress: optional callable(generation, maxiter).
    """
    from scipy.optimize import differential_evolution

    from .runs import CycleRun

    check_seed(seed)
    smallest, scales, ftol, refine_iterations, refine_ftol = 1e-14, 4, 0.0, 200, 1e-14
    if problem.design.runs_in_time:
        # a batch of up to ~100 designs in time costs about as much as one (the time steps' overhead), so
        # the search takes few, wide batches: a few generations of a large population, a polish that polls
        # twelve scales at once and stops refining once a round gains less than 1e-9 (relative); SLSQP's
        # points cost a batch each, so it is held to 30 steps and a looser tolerance
        popsize, maxiter, smallest, scales, ftol = max(popsize, 40), min(maxiter, 8), 1e-9, 12, 1e-9
        refine_iterations, refine_ftol = 30, 1e-10

    t0 = time.perf_counter()
    d = len(problem.variables)
    # the scale of the objective: the envelope of the design as configured (any positive number would do)
    centre = problem.to_physical(np.full((1, d), 0.5))
    result, _, _, _ = problem.evaluate(centre)
    env = float(result.envelope_J[0])
    per = {"harvested": 1.0, "per_volume": float(result.membrane.volume_m3[0]),
           "per_mass": float(result.membrane.mass_kg[0]) * 1e3,
           "power": 1.0 / float(result.frequency_Hz[0]), "efficiency": env}[problem.objective]
    scale = env / per if env > 0 and np.isfinite(per) and per > 0 else 1.0

    generation = 0

    def callback(*_args, **_kw):
        nonlocal generation
        generation += 1
        if progress is not None:
            progress(generation, maxiter)

    def f(U):
        return problem.score(np.asarray(U, float).T, scale)

    u0 = None if x0 is None else np.clip((np.asarray(x0, float) - problem.lower) / (problem.upper - problem.lower), 0, 1)

    def search(seed_, u0_):
        de = differential_evolution(f, [(0.0, 1.0)] * d, vectorized=True, updating="deferred", seed=seed_,
                                    popsize=popsize, maxiter=maxiter, tol=1e-6, atol=0.0, polish=False,
                                    init="latinhypercube", x0=u0_, callback=callback)
        u, fu = _polish(f, np.clip(de.x, 0.0, 1.0), float(de.fun), smallest=smallest, scales=scales, ftol=ftol)
        # within limits: follow the binding limits (in 1-D none curves; a probability estimated from samples
        # is a step function, no constraint for SLSQP)
        if fu < 0 and d > 1 and refine_iterations and problem.reliability is None:
            v, fv = _refine(problem, u, fu, scale, maxiter=refine_iterations, ftol=refine_ftol)
            if fv < fu:
                u, fu = _polish(f, v, fv, step=1e-4, smallest=smallest, scales=scales, ftol=ftol)
        return u, fu

    u, fu = search(seed, u0)
    alternative = None
    if fu < 0 and d > 1 and not problem.design.runs_in_time:
        # a second search from another seed: an optimum that is not unique (the objective flat along a family
        # of designs, such as the energy per volume along phi_in / L3) shows as another point of the same value
        u2, f2 = search(seed + 1 if seed < 2**32 - 1 else seed - 1, None)
        if f2 < fu - FLAT_RTOL * abs(fu):
            u, fu, u2, f2 = u2, f2, u, fu  # the second search found more: it is the optimum
        if abs(f2 - fu) <= FLAT_RTOL * abs(fu) and np.max(np.abs(u2 - u)) > FLAT_DISTANCE:
            alternative = {v.path: float(x) for v, x in zip(problem.variables, problem.to_physical(u2[None, :])[0])}
    x = problem.to_physical(u[None, :])[0]
    result, obj, ok, _ = problem.evaluate(x[None, :])
    best = {v.path: float(xi) for v, xi in zip(problem.variables, x)}
    design = problem.design.replace(**best)
    run = CycleRun(design, result)
    binding = _binding(problem, result, u) if ok[0] else []
    p = None
    if problem.reliability is not None:
        p = float(problem._reliability.probability({k: np.array([v]) for k, v in best.items()})[0])
        if ok[0] and p - problem.reliability <= 1.0 / problem.reliability_samples + 1e-12:  # one sample from it
            binding = ["reliability"] + binding
    return Optimum(problem, best, float(obj[0]), bool(ok[0]), design, run, binding,
                   problem.evaluations, time.perf_counter() - t0, generation, p, alternative)


def _polish(f, u, fu, step: float = 0.02, smallest: float = 1e-14, rounds: int = 200, scales: int = 4,
            ftol: float = 0.0):
    """A bounded compass search from the evolved optimum, each round one batch: the points
    u +- step * 2^-j e_k for every k and j < scales; move to the best of them when it is better, and
    unless it gained more than ``ftol`` (relative), shrink the step by 2^(scales - 2) (the next poll
    overlaps the finest two scales of this one). It closes in on an optimum that sits on the edge of the
    limits (where the objective stops, not where its gradient vanishes) as fast as on a smooth one."""
    d = u.size
    offsets = np.concatenate([s * np.eye(d) * 0.5**j for j in range(scales) for s in (1.0, -1.0)])
    for _ in range(rounds):
        if step < smallest:
            break
        cand = np.clip(u + step * offsets, 0.0, 1.0)
        fc = f(cand.T)
        k = int(np.argmin(fc))
        gain, worth = fu - fc[k], ftol * abs(fu) if ftol else 0.0  # the gain a round must make, from before it
        if gain > 0:
            u, fu = cand[k], float(fc[k])
        if not gain > worth:
            step *= 0.5 ** (scales - 2)
    return u, fu


def _refine(problem: Problem, u, fu, scale: float, maxiter: int = 200, h: float = 1e-7, ftol: float = 1e-14):
    """A constrained local search from u: SLSQP on the unit cube, the objective and every check's slack
    (slack >= 0: within that limit; a limit the cycle rides has slack 0 throughout, so no margin can be
    asked) with forward-difference derivatives, each point and its d neighbours one batch. Where the
    optimum lies on a limit that curves across the axes the compass search stalls short of it; this
    follows the limit. Returns the best point within limits it evaluated, or (u, fu) if none is better
    (the compass search then closes in from it: SLSQP's iterates may stray a little outside the limits)."""
    from scipy.optimize import minimize

    d = u.size
    cache = {}
    best = [u, fu]

    def at(x):
        key = np.asarray(x, float).tobytes()
        if key not in cache:
            x = np.clip(np.asarray(x, float), 0.0, 1.0)
            steps = np.where(x + h <= 1.0, h, -h)  # stay in the box
            X = np.vstack([x, x + np.diag(steps)])
            _, obj, ok, _, S = problem.evaluate(problem.to_physical(X), slacks=True)
            f = np.where(np.isfinite(obj), -obj / scale, _OUTSIDE)
            k = int(np.argmin(np.where(ok, f, np.inf)))
            if ok[k] and f[k] < best[1]:
                best[:] = [X[k], float(f[k])]
            cache[key] = (f[0], (f[1:] - f[0]) / steps, S[0], ((S[1:] - S[0]) / steps[:, None]).T)
        return cache[key]

    try:
        minimize(lambda x: at(x)[0], u, jac=lambda x: at(x)[1], method="SLSQP", bounds=[(0.0, 1.0)] * d,
                 constraints=[{"type": "ineq", "fun": lambda x: at(x)[2], "jac": lambda x: at(x)[3]}],
                 options={"maxiter": maxiter, "ftol": ftol})
    except (ValueError, np.linalg.LinAlgError):
        pass
    return best[0], best[1]


@dataclass(frozen=True)
class ParetoPoint:
    margin: float
    optimum: Optimum


@dataclass
class Pareto:
    """The best objective against one required margin: a :class:`ParetoPoint` per margin value."""

    design: Design
    variables: list
    objective: str
    margin: str
    points: list

    @property
    def margin_unit(self) -> str:
        return "Pa" if self.margin == "tension" else ""

    @property
    def objective_label(self) -> str:
        """The objective as a figure's axis names it: what it is [unit]."""
        what, unit, _ = OBJECTIVES[self.objective]
        return f"{what} [{unit}]"

    @property
    def feasible(self) -> bool:
        """Some margin value admits a design within the limits."""
        return any(p.optimum.feasible for p in self.points)

    def rows(self) -> list[dict]:
        """Per margin value: the objective (None where no design meets the limits), within limits, the fraction
        of the envelope, what binds and the varied parameters' values (SI)."""
        return [{"margin": p.margin, "objective": p.optimum.objective if p.optimum.feasible else None,
                 "within_limits": p.optimum.feasible, "fraction_of_envelope": p.optimum.fraction_of_envelope,
                 "binding": p.optimum.binding, **dict(p.optimum.best)} for p in self.points]

    def to_dict(self, figures: list[str] | None = None) -> dict:
        """The JSON document of ``deg optimize --pareto --json``."""
        return {"config": self.design.name, "shape": self.design.shape, "objective_name": self.objective,
                "objective_unit": OBJECTIVES[self.objective][1], "margin": self.margin,
                "margin_unit": self.margin_unit, "points": self.rows(), "figures": list(figures or [])}

    def write_csv(self, path) -> None:
        """The rows as a CSV file (SI units; a list, such as what binds, joined by ";"), written whole or not
        at all."""
        import csv

        from .files import atomic_path

        rows = self.rows()
        try:
            with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=list(rows[0]))
                w.writeheader()
                for r in rows:
                    w.writerow({k: ";".join(v) if isinstance(v, list) else v for k, v in r.items()})
        except OSError as exc:
            raise ParameterError(lambda p, exc=exc: f"{p('csv')}: cannot write {path} ({exc.strerror or exc})") from None


def pareto_values(text: str, steps: int):
    """The margin and its values of a trace ``"LIMIT=LOW..HIGH"`` with ``steps`` values."""
    limit, eq, rng = text.partition("=")
    limit = limit.strip()
    if not eq:
        raise ParameterError(lambda p: f"{p('pareto')}: {text!r}: give LIMIT=LOW..HIGH (e.g. breakdown=1..2)")
    if limit not in MARGINS:
        raise ParameterError(lambda p: f"{p('pareto')}: {limit!r} is not a limit with a margin (limits: "
                             f"{', '.join(MARGINS)})")
    lo, hi = split_range(rng, "pareto", limit)
    lo, hi = parse_margin((limit, lo), "pareto").value, parse_margin((limit, hi), "pareto").value
    if not lo < hi:
        raise ParameterError(lambda p: f"{p('pareto')}: {limit}={rng}: the range is empty (LOW must be below HIGH)")
    if steps < 2:
        raise ParameterError(lambda p: f"{p('steps')}: need at least 2 margin values, got {steps}")
    return limit, np.linspace(lo, hi, steps)


def pareto(design: Design, variables, objective: str, margins: list[Margin], trace: str, values, seed: int = 0,
           progress=None) -> list[ParetoPoint]:
    """The best objective against one required margin (``trace``, at each of ``values``), the other
    margins held; each optimisation starts from the previous optimum."""
    points = []
    x0 = None
    for k, value in enumerate(values):
        ms = [m for m in margins if m.limit != trace] + [Margin(trace, float(value))]
        problem = Problem(with_margins(design, ms), variables, objective, ms)
        opt = optimize(problem, seed=seed, x0=x0)
        if opt.feasible:
            x0 = [opt.best[v.path] for v in variables]
        points.append(ParetoPoint(float(value), opt))
        if progress is not None:
            progress(k + 1, len(values))
    return points

"""The public Python API: the same engine, results and documents as the command line.

    import degcli as deg
    design = deg.load("configs/vhb4910.toml")      # or deg.load() for the bundled seed
    result = deg.run_cycle(design)                 # one design: plain floats
    result.harvested_J
    result.to_dict()                               # equal to `deg cycle run --json --no-plot`
    report = deg.check_limits(design)              # margins, window, pull-in, violations
    table = deg.sweep(design, "lambda_m", 1.5, 5.0, steps=200)

See docs/api.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .design import Design
from .errors import ConfigError
from .runs import CycleRun
from .sweeping import SweepResult, open_sweep  # noqa: F401  (the public API)
from .sweeps import parse_axis_spec  # noqa: F401  (the public API: NAME=LOW..HIGH[:STEPS[:log]])


def load(path: str | Path | None = None) -> Design:
    """A design from a TOML config (no path: the bundled seed config). Raises ConfigError."""
    return Design.load(path)


def materials() -> list[dict]:
    """The bundled material parameter sets (``material.preset = NAME`` in a config): per set its ``preset``
    name and its [material] table (name, model, source, ...)."""
    from .presets import preset_material, preset_names

    return [{"preset": name, **preset_material(name)} for name in preset_names()]


def material_toml(name: str) -> str:
    """A bundled material set as TOML, comments included (ready to paste into a config). Raises ConfigError."""
    from .presets import preset_text

    return preset_text(name)


def material_models() -> list[str]:
    """The names of the registered hyperelastic models (``[material] model``)."""
    from .config import model_names

    return model_names()


def _as_design(design) -> Design:
    if isinstance(design, Design):
        return design
    return Design.load(design)


def run_cycle(design) -> CycleRun:
    """Compute the cycle of one design (a Design or a config path)."""
    from .core.cycles import run_cycle as run

    design = _as_design(design)
    membrane, spec = design.batch()
    return CycleRun(design, run(membrane, spec, design.shape))


@dataclass(frozen=True)
class Comparison:
    """Several cycle shapes of one design: a :class:`CycleRun` per shape, and the rows of
    ``deg cycle compare --json``."""

    design: Design
    runs: dict
    skipped: dict = None  # shape -> why the config cannot run it (when the shapes were not chosen)

    @property
    def envelope_J(self) -> float:
        """The most a cycle within the limits converts over the design's stretches [J]."""
        return float(next(iter(self.runs.values())).result.envelope_J[0])

    def rows(self) -> list[dict]:
        """Per shape: harvested [J], per volume [J/m^3] and mass [J/g], fraction of the envelope, the first
        violated limit (None when within limits) and where."""
        from .present.report import compare_row

        return [compare_row(run.result) for run in self.runs.values()]

    def to_dict(self, figures: list[str] | None = None) -> dict:
        from .present.report import json_value

        return {"config": self.design.name, "envelope_J": json_value(self.envelope_J), "rows": self.rows(),
                "skipped": dict(self.skipped or {}), "figures": list(figures or [])}


def compare(design, shapes=None) -> Comparison:
    """Run one design as several cycle shapes (default: every registered shape)."""
    from .core.cycles import SHAPES
    from .errors import ParameterError, worded

    design = _as_design(design)
    names = list(SHAPES) if shapes is None else list(dict.fromkeys(shapes))
    if not names:
        raise ParameterError(lambda p: f"{p('shapes')}: no shape given")
    for name in names:
        if name not in SHAPES:
            raise ParameterError(lambda p: f"{p('shapes')}: {name!r} is not a cycle shape (shapes: {', '.join(SHAPES)})")
    runs, skipped = {}, {}
    for name in names:
        try:
            d = design.replace(shape=name)
        except ConfigError as exc:
            if shapes is not None:
                raise ParameterError(lambda p, exc=exc: f"{p('shapes')}: {name}: {worded(exc.detail, p)}") from None
            skipped[name] = exc.detail  # by default, the shapes the config can run
            continue
        runs[name] = run_cycle(d)
    return Comparison(design, runs, skipped)


@dataclass(frozen=True)
class LimitsReport:
    """How far one design's cycle is from failure, computed once (:class:`~degcli.core.analysis.LimitsAnalysis`):
    ``margins`` per state, ``legs`` (the worst along each), ``window``
    (:class:`~degcli.core.margins.Window`), ``pull_in`` (:class:`~degcli.core.margins.PullIn`) and
    ``violations`` (:class:`~degcli.core.verdict.Violation` records, in the order the cycle meets them);
    ``to_dict()`` is the document of ``deg limits --json``."""

    design: Design
    analysis: object

    @property
    def result(self):
        """The cycle (:class:`~degcli.core.cycles.CycleResult`, a batch of one)."""
        return self.analysis.result

    @property
    def within_limits(self) -> bool:
        return self.analysis.within_limits

    @property
    def violations(self) -> list:
        return self.analysis.violations

    @property
    def margins(self) -> dict:
        """State key -> :class:`~degcli.core.analysis.StateMargins`."""
        return self.analysis.states

    @property
    def legs(self) -> dict:
        """Leg key (``c_d_prime``) -> :class:`~degcli.core.verdict.LegWorst`."""
        return self.analysis.legs

    @property
    def window(self):
        return self.analysis.window

    @property
    def pull_in(self):
        return self.analysis.pull_in

    def warnings(self) -> list:
        """What the user should know about the design (its config's warnings)."""
        return self.design.warnings()

    def to_dict(self, figures: list[str] | None = None) -> dict:
        """The JSON document of ``deg limits --json``."""
        from .present.report import limits_document

        return limits_document(self.analysis, self.design.name, figures, warnings=self.design.warnings())


def dead_load_stress(design: Design, dead_load) -> float:
    """The nominal stress [Pa] of a dead load (equal-biaxial, or along 1 of a strip): a force per edge
    ("2 N", F = s_P L2 L3) or a nominal stress ("10 kPa"); numbers are newtons, but text needs its unit (a bare
    "2" could be either). Raises ConfigError."""
    from .errors import ParameterError
    from .units import UnitError, parse_quantity

    g = design.config.geometry
    if isinstance(dead_load, str):
        try:
            bare = np.isfinite(float(dead_load))
        except ValueError:
            bare = False
        if bare:
            raise ParameterError(lambda p: f"{p('dead_load')}: {dead_load!r} has no unit; give a force per edge "
                                 f"(\"{dead_load.strip()} N\") or a nominal stress (\"{dead_load.strip()} kPa\")")
    if g.kind != "sheet":
        raise ParameterError(lambda p: f"{p('dead_load')}: a {g.kind} is loaded by a pressure; give "
                             f"{p('pressure')} instead")
    try:
        value = parse_quantity(dead_load, "force") / (g.L2 * g.L3)
    except UnitError as force_error:
        if "is not a force" not in str(force_error):
            raise ParameterError(lambda p, force_error=force_error: f"{p('dead_load')}: {force_error}") from None
        try:
            value = parse_quantity(dead_load, "pressure")
        except UnitError:
            raise ParameterError(lambda p: f"{p('dead_load')}: {dead_load!r} is neither a force per edge (\"2 N\") "
                                 "nor a nominal stress (\"10 kPa\")") from None
    if not (value >= 0 and np.isfinite(value)):
        raise ParameterError(lambda p: f"{p('dead_load')}: must be a finite load of at least 0, got {dead_load!r}")
    return float(value)


def held_pressure(design: Design, pressure) -> float:
    """The pressure [Pa] a balloon or a diaphragm is held at ("2 kPa"; numbers are pascals). Raises
    ParameterError."""
    from .errors import ParameterError
    from .units import UnitError, parse_quantity

    kind = design.config.geometry.kind
    if kind == "sheet":
        raise ParameterError(lambda p: f"{p('pressure')}: a sheet has no pressure (a balloon or a diaphragm "
                             f"does, [geometry] kind); give {p('dead_load')} instead")
    try:
        value = parse_quantity(pressure, "pressure")
    except UnitError as exc:
        raise ParameterError(lambda p, exc=exc: f"{p('pressure')}: {exc}") from None
    if not (value >= 0 and np.isfinite(value)):
        raise ParameterError(lambda p: f"{p('pressure')}: must be a finite pressure of at least 0, got {pressure!r}")
    return float(value)


def check_limits(design, dead_load=None, pressure=None) -> LimitsReport:
    """Margins at every state and along every leg, the operating window, pull-in (under an optional
    equal-biaxial dead load, see :func:`dead_load_stress`; a balloon or a diaphragm under an optional held
    ``pressure``, :func:`held_pressure`), a balloon's or a diaphragm's snap-through, and the verdict."""
    from .core.analysis import analyse_limits

    run = run_cycle(design)
    dead = 0.0 if dead_load is None else dead_load_stress(run.design, dead_load)
    held = None if pressure is None else held_pressure(run.design, pressure)
    return LimitsReport(run.design, analyse_limits(run.result, dead_stress_Pa=dead, pressure_Pa=held))


def dead_load(design, load):
    """The film's voltage-controlled pull-in under a dead load (as ``deg limits --dead-load``): ``load`` a
    force per edge ("2 N") or a nominal stress ("10 kPa"); a balloon or a diaphragm under a held pressure
    instead ("500 Pa", as ``deg limits --pressure``). Returns the :class:`~degcli.core.margins.PullIn`."""
    from .errors import ParameterError

    design = _as_design(design)
    try:
        if design.config.geometry.kind != "sheet":
            return check_limits(design, pressure=load).pull_in
        return check_limits(design, dead_load=load).pull_in
    except ParameterError as exc:  # (the load is this function's ``load``, whichever way check_limits takes it)
        raise exc.renamed(lambda p, name: p("load") if name in ("dead_load", "pressure") else p(name)) from None


def sweep(design, param, start=None, stop=None, steps: int = 100, log: bool = False, progress=None,
          sample: int | None = None, method: str = "lhs", seed: int = 0, out_data=None, scheduler=None,
          resume: bool = False, force: bool = False, envelope: bool = False,
          max_designs: int | None = None, csv=None, summary_beyond_memory: bool = False) -> SweepResult:
    """Sweep one parameter (a dotted path or alias; bounds as numbers in SI or strings with units; or a spec
    ``"lambda_m=1.5..5:200"``), or a grid: ``param`` a list of specs or (name, start, stop, steps[, log])
    tuples. The same engine as ``deg sweep``; everything is checked before any work.

    sample: draw this many designs in the box of the axes instead (``method`` lhs, sobol or random;
    ``seed``). out_data: also stream every design to this .parquet or .csv file (see :func:`open_sweep`); an
    existing one is replaced only with ``force`` (else :class:`~degcli.errors.OutputExists`); ``resume``: go
    on from the finished chunks an interrupted sweep to it left (the same file results; ``force`` starts
    it over). envelope: also each design's envelope and the fraction of it harvested (a second run of each).
    scheduler: run the chunks on dask ("dask", an address or a ``dask.distributed.Client``). progress:
    callable(designs done, designs). max_designs: refuse a larger sweep (:class:`~degcli.sweeping.TooManyDesigns`).
    csv: also write every design to this CSV file (refused, as ``out_data``, unless ``force``).

    Returns a :class:`SweepResult`: the rows in memory, up to :data:`~degcli.sweeping.MEMORY_LIMIT` designs;
    beyond it a sweep needs ``out_data`` (or ``summary_beyond_memory``: keep the summary alone). Interrupted by
    a signal or Ctrl-C: :class:`~degcli.sweeping.SweepInterrupted`."""
    from .sweeping import sweep as run

    return run(_as_design(design), param, start, stop, steps, log, progress, sample, method, seed, out_data,
               scheduler, resume, force, envelope, max_designs, csv, summary_beyond_memory)


def _optimisation_inputs(design, vary, margins, shape, seed):
    from .errors import ParameterError, worded
    from .optimization import parse_margins, parse_variables
    from .sweeps import check_seed

    check_seed(seed)
    design = _as_design(design)
    if shape is not None:
        try:
            design = design.replace(shape=shape)
        except ConfigError as exc:
            raise ParameterError(lambda p, exc=exc: f"{p('shape')}: {worded(exc.detail, p)}") from None
    if not vary:
        raise ParameterError(lambda p: f"{p('vary')}: give at least one parameter to vary (e.g. phi_in)")
    return design, parse_variables(design, vary), parse_margins(margins)


def optimize(design, vary, objective: str = "harvested", margins=(), shape: str | None = None, seed: int = 0,
             reliability: float | None = None, reliability_samples: int = 1000, progress=None, write=None):
    """Maximise the objective over the ``vary`` parameters within every limit and margin (as ``deg
    optimize``). vary: a name (its default range), a tuple (name, low, high) or a list of them; margins: strings such as
    ``"breakdown=1.2"`` or tuples (limit, value); reliability: the least probability of staying within
    limits under the design's ``[[uncertainty]]`` (``reliability_samples`` per design, common random
    numbers); progress: callable(generation, most generations); write: save the optimised config there when
    the optimum is within the limits and unique (``Optimum.written``; otherwise nothing is written and
    ``Optimum.unique`` or ``.feasible`` says why). Returns an :class:`~degcli.optimization.Optimum`."""
    from .optimization import Problem, optimize as run, with_margins

    design, variables, ms = _optimisation_inputs(design, vary, margins, shape, seed)
    opt = run(Problem(with_margins(design, ms), variables, objective, ms, reliability=reliability,
                      reliability_samples=reliability_samples, reliability_seed=seed), seed=seed, progress=progress)
    if write is not None and opt.feasible and opt.unique:
        from dataclasses import replace

        backup, _ = opt.write(write)
        opt = replace(opt, written=Path(write), backup=backup)
    return opt


def pareto(design, vary, trace: str, steps: int = 11, objective: str = "harvested", margins=(),
           shape: str | None = None, seed: int = 0, progress=None, csv=None, force: bool = False):
    """The best objective against one required margin (as ``deg optimize --pareto``): ``trace`` a range
    ``"LIMIT=LOW..HIGH"`` (e.g. ``"breakdown=1..2"``) of ``steps`` values, the other ``margins`` held, each
    optimisation starting from the previous optimum. csv: also write its rows there (an existing file only with
    ``force``, else :class:`~degcli.errors.OutputExists` before any work). Returns a
    :class:`~degcli.optimization.Pareto`."""
    from .optimization import Margin, Pareto, Problem, pareto as run, pareto_values, with_margins
    from .sweeping import refuse_existing

    design, variables, ms = _optimisation_inputs(design, vary, margins, shape, seed)
    limit, values = pareto_values(trace, steps)
    Problem(with_margins(design, ms), variables, objective, ms)
    for v in (values[0], values[-1]):  # every margin value must give valid designs before any work
        end = [m for m in ms if m.limit != limit] + [Margin(limit, float(v))]
        Problem(with_margins(design, end, "pareto"), variables, objective, end)
    if csv is not None:
        refuse_existing(Path(csv), force, "csv")
    points = run(design, variables, objective, ms, limit, values, seed, progress=progress)
    result = Pareto(design, variables, objective, limit, points)
    if csv is not None:
        result.write_csv(csv)
    return result


def uq(design, samples: int = 1000, method: str = "lhs", seed: int = 0, sensitivity: bool = False,
       sensitivity_samples: int | None = None, progress=None):
    """Propagate the design's ``[[uncertainty]]`` entries through its cycle (as ``deg uq``): the spread of
    the harvest, the probability of staying within limits, the limits violated and, with ``sensitivity``,
    Sobol indices. Returns a :class:`~degcli.uncertainty.UQResult` (``.to_pandas()`` of the samples)."""
    from .uncertainty import run_uq

    return run_uq(_as_design(design), samples, method, seed, sensitivity, sensitivity_samples, progress)

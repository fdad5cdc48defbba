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


def load(path: str | Path | None = None) -> Design:
    """A design from a TOML config (no path: the bundled seed config). Raises ConfigError."""
    return Design.load(path)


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
    """How far one design's cycle is from failure: the document of ``deg limits --json`` and the verdict.

    violations: :class:`~degcli.core.verdict.Violation` records, in the order the cycle meets them.
    """

    design: Design
    result: object
    document: dict
    violations: list

    @property
    def within_limits(self) -> bool:
        return not self.violations

    @property
    def window(self) -> dict:
        return self.document["window"]

    @property
    def pull_in(self) -> dict:
        return self.document["pull_in"]

    def to_dict(self, figures: list[str] | None = None) -> dict:
        """The JSON document of ``deg limits --json``."""
        return {**self.document, "figures": list(figures or [])}


def dead_load_stress(design: Design, dead_load) -> float:
    """The nominal stress [Pa] of a dead load (equal-biaxial, or along 1 of a strip): a force per edge
    ("2 N", F = s_P L2 L3) or a nominal stress ("10 kPa"); numbers are newtons. Raises ConfigError."""
    from .errors import ParameterError
    from .units import UnitError, parse_quantity

    g = design.config.geometry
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


def check_limits(design, dead_load=None) -> LimitsReport:
    """Margins at every state and along every leg, the operating window, pull-in (under an optional
    equal-biaxial dead load, see :func:`dead_load_stress`) and the verdict."""
    from .core.verdict import verdict
    from .present.report import limits_document

    run = run_cycle(design)
    dead = 0.0 if dead_load is None else dead_load_stress(run.design, dead_load)
    doc = limits_document(run.result, run.design.name, warnings=run.design.warnings(), dead_stress_Pa=dead)
    return LimitsReport(run.design, run.result, doc, verdict(run.result).violations(0))


@dataclass(frozen=True)
class SweepResult:
    """Every design of a sweep: the columns of ``deg sweep --csv`` (numpy arrays, SI), the axes and
    the best design within limits (its row index, or None)."""

    design: Design
    axes: list
    columns: dict
    best: int | None
    sampled: bool = False
    #: the sample drawn instead of the grid (``sweeps.Sample``: its method and seed), or None
    plan: object = None

    def __len__(self) -> int:
        return len(self.columns["energy_J.harvested"])

    def __getitem__(self, column: str) -> np.ndarray:
        return self.columns[column]

    @property
    def best_row(self) -> dict | None:
        """The best design's row (column -> value), or None when no design is within limits."""
        if self.best is None:
            return None
        return {k: v[self.best].item() if hasattr(v[self.best], "item") else v[self.best]
                for k, v in self.columns.items()}

    def to_dict(self, figures: list[str] | None = None) -> dict:
        """The JSON document of ``deg sweep --json``: the swept parameters, the grid's shape (or the sample),
        the best design within limits (and, in time, the best power), every design and the figures."""
        from .present.report import json_value
        from .sweeps import best_index

        cols, n = self.columns, len(self)

        def row(i):
            return None if i is None else {k: json_value(v[i]) for k, v in cols.items()}

        plan = self.plan
        return {
            "config": self.design.name, "parameters": [a.path for a in self.axes],
            "shape": [n] if self.sampled else [a.values.size for a in self.axes],
            "sample": None if plan is None else {"method": plan.method, "seed": plan.seed, "designs": n},
            "best": row(self.best),
            **({"best_power": row(best_index(cols, "power_W"))} if "power_W" in cols else {}),
            "points": [row(i) for i in range(n)],
            "figures": list(figures or []),
        }

    def to_xarray(self):
        """The grid as an xarray Dataset: one dimension per swept parameter (its values as the coordinate,
        its SI unit as the ``units`` attribute), every other column a variable (xarray is an optional
        extra, imported only here)."""
        if self.sampled:
            raise ValueError("a sample is not a grid: use to_pandas()")
        return grid_dataset([(a.path, a.unit, a.values.size) for a in self.axes], self.columns,
                            {"config": self.design.name, "shape": self.design.shape})

    def to_pandas(self):
        """A pandas DataFrame of the columns (pandas is an optional extra, imported only here)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_pandas needs pandas: pip install 'deg[pandas]' (or pip install pandas)") from None
        return pd.DataFrame(self.columns)


def grid_dataset(axes, columns: dict, attrs: dict):
    """An xarray Dataset of a grid's flattened columns (first axis slowest): axes a list of (path, SI unit,
    points);
    one dimension per axis (coordinate: the axis's values, ``units`` attribute), every other column a
    variable. xarray is an optional extra, imported only here."""
    try:
        import xarray as xr
    except ImportError:
        raise ImportError("needs xarray: pip install -e '.[scale]' (or pip install xarray)") from None
    dims = [p for p, _, _ in axes]
    shape = [int(m) for _, _, m in axes]
    n = len(next(iter(columns.values())))
    if int(np.prod(shape)) != n:
        raise ValueError(f"{n} designs are not a grid of {' x '.join(map(str, shape))}")
    coords = {}
    for k, (p, unit, _) in enumerate(axes):
        grid = np.asarray(columns[p]).reshape(shape)
        coords[p] = (p, grid[(0,) * k + (slice(None),) + (0,) * (len(dims) - k - 1)], {"units": unit})
    data = {k: (dims, np.asarray(v).reshape(shape)) for k, v in columns.items() if k not in dims}
    return xr.Dataset(data, coords, attrs=attrs)


def open_sweep(path):
    """Open a sweep's output (``deg sweep --out-data FILE``, a Parquet or CSV file or a partitioned folder):
    a grid as an xarray Dataset (dimensions = the swept parameters, their SI units as ``units``
    attributes, the file's metadata as the Dataset's attributes), a sample (``--sample``) as a pandas
    DataFrame (metadata in ``.attrs``). Needs pyarrow, and xarray or pandas."""
    from .sinks import read_sweep

    table, meta = read_sweep(path)
    if meta.get("sample") is not None or not meta.get("parameters"):
        frame = table.to_pandas()
        frame.attrs.update(meta)
        return frame
    columns = {k: table[k].to_numpy(zero_copy_only=False) for k in table.column_names}
    attrs = {k: v for k, v in meta.items() if k in ("config", "source", "shape")}
    return grid_dataset([(p["path"], p["unit"], p["points"]) for p in meta["parameters"]], columns, attrs)


def sweep(design, param, start=None, stop=None, steps: int = 100, log: bool = False, progress=None,
          sample: int | None = None, method: str = "lhs", seed: int = 0, out_data=None, scheduler=None,
          resume: bool = False, envelope: bool = False):
    """Sweep one parameter (a dotted path or alias; bounds as numbers in SI or strings with units), or a
    grid: ``param`` a list of (name, start, stop, steps[, log]) tuples. The same engine as ``deg sweep``.

    sample: draw this many designs in the box of the axes instead (``method`` lhs, sobol or random;
    ``seed``). out_data: also stream every design to this .parquet or .csv file (see :func:`open_sweep`);
    ``resume``: go on from the finished chunks an interrupted sweep to it left (the same file results);
    ``envelope``: also each design's envelope and the fraction of it harvested (a second run of each).
    scheduler: run the chunks on dask ("dask", an address or a ``dask.distributed.Client``). Returns a
    :class:`SweepResult` (the rows in memory)."""
    from .sweeps import MemorySink, Sample, best_index, make_axis, stream_sweep

    design = _as_design(design)
    if isinstance(param, str):
        axes = [make_axis(design, param, start, stop, steps, log)]
    else:
        axes = [make_axis(design, *spec, axis=k + 1) for k, spec in enumerate(param)]
    target = Sample(axes, sample, method, seed) if sample is not None else axes
    memory = MemorySink()
    if out_data is None:
        stream_sweep(design, target, [memory], progress=progress, scheduler=scheduler, envelope=envelope)
    else:
        from .sinks import FileSink, sweep_identity, sweep_metadata

        with FileSink(out_data, sweep_metadata(design, target), parts=scheduler is not None, resume=resume,
                      identity={**sweep_identity(design), "envelope": envelope}) as sink:
            stream_sweep(design, target, [memory, sink], progress=progress, scheduler=scheduler, envelope=envelope)
    columns = memory.columns()
    plan = target if sample is not None else None
    return SweepResult(design, axes, columns, best_index(columns), sampled=sample is not None, plan=plan)


def _optimisation_inputs(design, vary, margins, shape, seed):
    from .errors import ParameterError, worded
    from .optimization import check_seed, parse_margin, parse_variables

    check_seed(seed)
    design = _as_design(design)
    if shape is not None:
        try:
            design = design.replace(shape=shape)
        except ConfigError as exc:
            raise ParameterError(lambda p, exc=exc: f"{p('shape')}: {worded(exc.detail, p)}") from None
    if not vary:
        raise ParameterError(lambda p: f"{p('vary')}: give at least one parameter to vary (e.g. phi_in)")
    return design, parse_variables(design, vary), [parse_margin(m) for m in margins]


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
           shape: str | None = None, seed: int = 0, progress=None):
    """The best objective against one required margin (as ``deg optimize --pareto``): ``trace`` a range
    ``"LIMIT=LOW..HIGH"`` (e.g. ``"breakdown=1..2"``) of ``steps`` values, the other ``margins`` held, each
    optimisation starting from the previous optimum. Returns a :class:`~degcli.optimization.Pareto`."""
    from .optimization import Margin, Pareto, Problem, pareto as run, pareto_values, with_margins

    design, variables, ms = _optimisation_inputs(design, vary, margins, shape, seed)
    limit, values = pareto_values(trace, steps)
    Problem(with_margins(design, ms), variables, objective, ms)
    for v in (values[0], values[-1]):  # every margin value must give valid designs before any work
        end = [m for m in ms if m.limit != limit] + [Margin(limit, float(v))]
        Problem(with_margins(design, end, "pareto"), variables, objective, end)
    points = run(design, variables, objective, ms, limit, values, seed, progress=progress)
    return Pareto(design, variables, objective, limit, points)


def uq(design, samples: int = 1000, method: str = "lhs", seed: int = 0, sensitivity: bool = False,
       sensitivity_samples: int | None = None, progress=None):
    """Propagate the design's ``[[uncertainty]]`` entries through its cycle (as ``deg uq``): the spread of
    the harvest, the probability of staying within limits, the limits violated and, with ``sensitivity``,
    Sobol indices. Returns a :class:`~degcli.uncertainty.UQResult` (``.to_pandas()`` of the samples)."""
    from .uncertainty import run_uq

    return run_uq(_as_design(design), samples, method, seed, sensitivity, sensitivity_samples, progress)

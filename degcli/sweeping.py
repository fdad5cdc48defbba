"""A sweep as one call: its designs planned and checked before any work, run into memory and files, and its
result (``deg sweep`` and :func:`degcli.sweep`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .design import Design
from .errors import Interrupted, OutputExists, ParameterError

#: the most designs a sweep keeps in memory (its columns: tables, figures, JSON, CSV); a larger one keeps
#: its summary (the best designs, a subsample of rows) and streams its rows to a file
MEMORY_LIMIT = 2_000_000
#: the rows a sweep too large for memory keeps for a table, spread evenly over it
KEPT_ROWS = 21


class TooManyDesigns(ParameterError):
    """A sweep of more designs than allowed: by the caller (``parameter`` "max_designs"), or than memory holds
    for what was asked ("csv", "out_data"); refused before any work."""

    def __init__(self, words, designs: int, limit: int, parameter: str = "max_designs"):
        super().__init__(words)
        self.designs, self.limit, self.parameter = designs, limit, parameter


class SweepInterrupted(Interrupted):
    """A sweep stopped by a signal: of ``designs``, ``done`` were finished and kept in ``work_folder`` for a
    resume (``out_data`` None: nothing was kept)."""

    def __init__(self, signal_name: str, exit_code: int, designs: int, done: int = 0, out_data=None,
                 work_folder=None):
        super().__init__(signal_name, exit_code)
        self.designs, self.done, self.out_data, self.work_folder = designs, done, out_data, work_folder


@dataclass(frozen=True)
class SweepResult:
    """Every design of a sweep: the columns of ``deg sweep --csv`` (numpy arrays, SI), the axes and
    the best design within limits (its row index, or None).

    A sweep of more than :data:`MEMORY_LIMIT` designs holds no columns (None): its ``summary`` has the best
    designs and an even subsample of rows, and its rows are in ``out_data``."""

    design: Design
    axes: list
    columns: dict | None
    best: int | None
    sampled: bool = False
    #: the sample drawn instead of the grid (``sweeps.Sample``: its method and seed), or None
    plan: object = None
    #: what the sweep kept while streaming (``sweeps.SweepSummary``), or None
    summary: object = None
    #: the file (or, ``out_parts`` > 0, the folder of part files) the rows were streamed to, or None
    out_data: Path | None = None
    out_format: str | None = None
    out_parts: int = 0
    #: of the designs, those a resume read back from the interrupted run
    resumed_designs: int = 0

    def __len__(self) -> int:
        if self.columns is None:
            return self.summary.size
        return len(self.columns["energy_J.harvested"])

    def __getitem__(self, column: str) -> np.ndarray:
        return self._columns()[column]

    def _columns(self) -> dict:
        if self.columns is None:
            where = (f"read them from {self.out_data} (open_sweep)" if self.out_data is not None else
                     "only its summary was kept")
            raise ValueError(f"the sweep's {len(self)} designs are more than it holds in memory ({MEMORY_LIMIT}): "
                             f"{where}")
        return self.columns

    @property
    def best_row(self) -> dict | None:
        """The best design's row (column -> value), or None when no design is within limits."""
        if self.columns is None:
            return self.summary.best_row
        from .sweeps import row_of

        return None if self.best is None else row_of(self.columns, self.best)

    @property
    def best_power_row(self) -> dict | None:
        """Cycles in time: the row of the design with the best average power within limits (else None)."""
        if self.columns is None:
            return self.summary.best_power_row
        from .sweeps import best_index, row_of

        i = best_index(self.columns, "power_W") if "power_W" in self.columns else None
        return None if i is None else row_of(self.columns, i)

    @property
    def event_column(self) -> str:
        """The column naming the event that ends the shape's free leg (``d_prime_event``, ...)."""
        from .core.cycles import SHAPES

        return SHAPES[self.design.shape].event_column

    def warnings(self) -> list:
        """What the user should know about the design and the sample."""
        return self.design.warnings() + (self.plan.warnings() if self.plan is not None else [])

    def to_dict(self, figures: list[str] | None = None) -> dict:
        """The JSON document of ``deg sweep --json``: the swept parameters, the grid's shape (or the sample),
        the best design within limits (and, in time, the best power), every design and the figures."""
        from .present.report import json_value
        from .sweeps import best_index

        cols, n = self._columns(), len(self)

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

    def write_csv(self, path, force: bool = False, parameter: str = "path") -> Path:
        """Write every design to a CSV file (SI units, full precision), atomically; an existing file is
        refused (:class:`~degcli.errors.OutputExists`) unless ``force``. parameter: how errors name the path."""
        from .files import atomic_path

        path = Path(path)
        cols = self._columns()
        refuse_existing(path, force, parameter)
        try:
            with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
                fh.write(",".join(cols) + "\n")
                # numbers at full precision (repr) and event names: no cell needs quoting, so rows are
                # joined directly, in blocks (csv.writer takes ~8 s per million rows of this width)
                n = len(self)
                for start in range(0, n, 100_000):
                    texts = [[str(x) for x in a[start:start + 100_000].tolist()] for a in cols.values()]
                    fh.write("\n".join(map(",".join, zip(*texts))) + "\n")
        except OSError as exc:
            raise ParameterError(lambda p, exc=exc: f"{p(parameter)}: cannot write {path} ({exc.strerror or exc})") from None
        return path

    def to_xarray(self):
        """The grid as an xarray Dataset: one dimension per swept parameter (its values as the coordinate,
        its SI unit as the ``units`` attribute), every other column a variable (xarray is an optional
        extra, imported only here)."""
        if self.sampled:
            raise ValueError("a sample is not a grid: use to_pandas()")
        return grid_dataset([(a.path, a.unit, a.values.size) for a in self.axes], self._columns(),
                            {"config": self.design.name, "shape": self.design.shape})

    def to_pandas(self):
        """A pandas DataFrame of the columns (pandas is an optional extra, imported only here)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_pandas needs pandas: pip install 'deg[pandas]' (or pip install pandas)") from None
        return pd.DataFrame(self._columns())


def refuse_existing(path: Path, force: bool, parameter: str, folder_ok: bool = False) -> None:
    """Refuse to replace what is at ``path`` (:class:`OutputExists`) unless ``force``; a folder is refused
    even so unless the output is itself one (``folder_ok``)."""
    if path.is_dir() and not folder_ok:
        raise ParameterError(lambda p: f"{p(parameter)}: {path} is a folder")
    if path.exists() and not force:
        raise OutputExists(lambda p: f"{p(parameter)}: {path} exists; pass {p('force')} to overwrite it", path)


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


def sweep_axes(design: Design, param, start=None, stop=None, steps: int = 100, log: bool = False) -> list:
    """The axes of a sweep: ``param`` one parameter (a dotted path or alias, with ``start``/``stop``, or a
    spec ``"NAME=LOW..HIGH[:STEPS[:log]]"``) or a list of specs or (name, start, stop[, steps[, log[, spec]]])
    tuples (spec: the text the axis was given as, which a message about it names). Every axis is validated, and
    a parameter given twice is refused."""
    from .sweeps import make_axis, parse_axis_spec

    if isinstance(param, str):
        name, lo, hi, n, lg = parse_axis_spec(design, param, steps)
        if lo is not None and (start is not None or stop is not None or log):
            raise ParameterError(lambda p: f"{p('param')}: {param!r} gives its range; give {p('start')}, "
                                 f"{p('stop')} and {p('log')} only with a bare name")
        specs = [(name, start, stop, steps, log)] if lo is None else [(name, lo, hi, n, lg)]
    else:
        specs = [parse_axis_spec(design, s, steps) if isinstance(s, str) else tuple(s) for s in param]
    # what each axis was given as, where a spec gave its range (a caller's tuple may end with it)
    given = [param] if isinstance(param, str) else [s if isinstance(s, str) else (s[5] if len(s) > 5 else None)
                                                    for s in param]
    specs = [spec[:5] for spec in specs]
    if not specs:
        raise ParameterError(lambda p: f"{p('param')}: name a parameter to sweep (e.g. lambda_m=1.5..5:50)")
    axes = []
    for k, spec in enumerate(specs):
        try:
            axes.append(make_axis(design, *spec, axis=k + 1))
        except ParameterError as exc:
            source = given[k] if k < len(given) else None
            if not isinstance(source, str) or "=" not in source:
                raise
            # (a range given in the spec itself: its message names the spec, not the options of a classic axis)
            raise exc.renamed(lambda p, _name: f"{p('param')} {source!r}") from None
    paths = [a.path for a in axes]
    for k, path in enumerate(paths):
        if path in paths[:k]:
            raise ParameterError(lambda p: f"{p('param')}: {path} is given twice")
    return axes


def sweep(design: Design, param, start=None, stop=None, steps: int = 100, log: bool = False, progress=None,
          sample: int | None = None, method: str = "lhs", seed: int = 0, out_data=None, scheduler=None,
          resume: bool = False, force: bool = False, envelope: bool = False,
          max_designs: int | None = None, csv=None, summary_beyond_memory: bool = False) -> SweepResult:
    """The sweep of :func:`degcli.sweep`, checked whole before any work (nothing is created, replaced or
    removed before every check passed): axes and their range, sample, the designs' count against
    ``max_designs`` (:class:`TooManyDesigns`), the outputs (``out_data``, ``csv``: an existing file only with
    ``force``, else :class:`~degcli.errors.OutputExists`) and an interrupted sweep's work. More designs than
    :data:`MEMORY_LIMIT` need ``out_data``, or ``summary_beyond_memory`` (keep the summary alone: the best
    designs and a subsample of rows). Interrupted by a signal or Ctrl-C, it raises :class:`SweepInterrupted`
    (what was done, and where it is kept)."""
    from .sweeps import (MOST_DESIGNS, MemorySink, Sample, best_index, check_axes, check_seed, grid_size,
                         spread_indices, stream_sweep)

    check_seed(seed)
    axes = sweep_axes(design, param, start, stop, steps, log)
    check_axes(design, axes)  # before any output is touched
    plan = Sample(axes, sample, method, seed) if sample is not None else None
    target = plan if plan is not None else axes
    n = plan.size if plan is not None else grid_size(axes)
    if plan is None and n > MOST_DESIGNS:
        raise TooManyDesigns(lambda p: f"{p('param')}: the grid has {n} designs, more than one sweep runs "
                             f"({MOST_DESIGNS}); give fewer points per axis, or {p('sample')} a box", n, MOST_DESIGNS,
                             "param")
    if max_designs is not None and n > max_designs:
        raise TooManyDesigns(lambda p: f"{p('max_designs')}: {n} designs are more than {max_designs}", n, max_designs)
    in_memory = n <= MEMORY_LIMIT
    if not in_memory and csv is not None:
        raise TooManyDesigns(lambda p: f"{p('csv')}: {n} designs are more than a sweep holds in memory "
                             f"({MEMORY_LIMIT}); stream them to a .csv or .parquet file ({p('out_data')})", n,
                             MEMORY_LIMIT, "csv")
    if not in_memory and out_data is None and not summary_beyond_memory:
        raise TooManyDesigns(lambda p: f"{p('out_data')}: {n} designs are more than a sweep holds in memory "
                             f"({MEMORY_LIMIT}); stream them to a file, or keep their summary alone "
                             f"({p('summary_beyond_memory')})", n, MEMORY_LIMIT, "out_data")
    if csv is not None:
        csv = Path(csv)
        if out_data is not None and csv.resolve() == Path(out_data).resolve():
            raise ParameterError(lambda p: f"{p('csv')}: {csv} is also {p('out_data')}; give two files")
    sink = _file_sink(design, target, out_data, scheduler, resume, force, envelope)
    if csv is not None:
        refuse_existing(csv, force, "csv")
    memory = MemorySink() if in_memory else None
    sinks = [s for s in (memory, sink) if s is not None]

    def report(done):
        if progress is not None:
            progress(done, n)

    def run():
        return stream_sweep(design, target, sinks, keep=spread_indices(n, KEPT_ROWS), progress=report,
                            scheduler=scheduler, envelope=envelope)

    try:
        if sink is None:
            summary = run()
        else:
            with sink:
                summary = run()
    except (Interrupted, KeyboardInterrupt) as exc:
        name, code = (exc.signal_name, exc.exit_code) if isinstance(exc, Interrupted) else ("SIGINT", 130)
        if sink is None:
            raise SweepInterrupted(name, code, n) from None
        from .sinks import interrupted_sweep, work_folder

        left = interrupted_sweep(sink.path) or {"done": 0}
        raise SweepInterrupted(name, code, n, left["done"], sink.path, work_folder(sink.path)) from None
    except OSError as exc:
        if sink is None:
            raise
        raise ParameterError(lambda p, exc=exc: f"{p('out_data')}: cannot write {sink.path} "
                             f"({exc.strerror or exc})") from None
    columns = memory.columns() if memory is not None else None
    best = best_index(columns) if columns is not None else summary.best
    result = SweepResult(design, axes, columns, best, sampled=plan is not None, plan=plan, summary=summary,
                         out_data=None if sink is None else sink.path, out_format=None if sink is None else sink.format,
                         out_parts=sink.part_count if sink is not None and sink.parts else 0,
                         resumed_designs=0 if sink is None else sink.resumed_rows)
    if csv is not None:
        result.write_csv(csv, force=True, parameter="csv")  # checked above, before any work
    return result


def _file_sink(design, target, out_data, scheduler, resume: bool, force: bool, envelope: bool):
    """The file sink of ``out_data`` (None without one), after every check that it may be written."""
    if out_data is None:
        if resume:
            raise ParameterError(lambda p: f"{p('resume')}: only a sweep streamed to a file ({p('out_data')}) can "
                                 "go on where it stopped")
        return None
    from .sinks import FileSink, interrupted_sweep, sweep_identity, sweep_metadata, work_folder

    out_data = Path(out_data)
    # on dask, each worker writes its chunks: a folder of parts
    sink = FileSink(out_data, sweep_metadata(design, target), parts=scheduler is not None, resume=resume,
                    identity={**sweep_identity(design), "envelope": envelope})  # checks suffix, pyarrow
    left = interrupted_sweep(out_data)
    if left is not None and left["running"]:
        raise ParameterError(lambda p: f"{p('out_data')}: another deg is writing the sweep to {out_data} now "
                             f"({work_folder(out_data)})")
    if left is not None and not resume and not force:
        raise ParameterError(lambda p: f"{p('out_data')}: an interrupted sweep to {out_data} is in "
                             f"{work_folder(out_data)} ({left['done']} designs done); add {p('resume')} to go on, "
                             f"or {p('force')} to start over")
    if resume and left is None and out_data.exists() and not force:
        # nothing to go on with: the file is another's, or a finished sweep's (refused, not asked about: a resume
        # was asked for, not a replacement)
        raise ParameterError(lambda p: f"{p('resume')}: there is no interrupted sweep to {out_data} to go on with "
                             f"(no {work_folder(out_data)}), and {out_data} exists; pass {p('force')} to replace it")
    if not (resume and left is not None):  # a resume replaces what its run would have
        refuse_existing(out_data, force, "out_data", folder_ok=sink.parts)
    return sink


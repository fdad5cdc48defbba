"""Design sweeps: which parameter, over what range, validated, and run on the batch engine.

A parameter is a numeric value of the design by its dotted path (``cycle.lambda_m``,
``geometry.L3``, ``material.mu.0``, ``material.breakdown.coefficients.3``) or an alias
(:meth:`Design.aliases`); its dimension comes from the design's parameter table. Values are SI
(breakdown coefficients in the config's breakdown unit).
"""

from __future__ import annotations

import contextvars
import math
import os
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError, ParameterError, Words, worded
from .design import Design
from .units import UnitError, parse_quantity


@dataclass(frozen=True)
class Axis:
    """One swept parameter: its path, SI unit and values (SI)."""

    path: str
    values: np.ndarray
    log: bool = False
    unit: str = ""


def parse_value(design: Design, path: str, value, parameter: str) -> float:
    """A value of the parameter at path, given as ``parameter`` (a number in SI or a string with units)."""
    dim = design.parameters()[path].dimension
    try:
        return parse_quantity(value, dim)
    except UnitError as exc:
        raise ParameterError(lambda p, exc=exc: f"{p(parameter)}: {exc} (for {path})") from None


def default_range(design: Design, path: str, others=()) -> tuple[float, float]:
    """A sensible range for a parameter when none is given. others: (path, low, high) of parameters varied
    with it; the priming voltage's range then covers the operating window at every corner of their box (a
    thicker film or a larger lambda_m takes a higher voltage)."""

    cfg = design.config
    c = cfg.cycle
    values = design.values()
    if path == "cycle.lambda_m":
        hi = cfg.material.breakdown.stretch_range[1]
        if cfg.material.rupture_stretch is not None:
            hi = min(hi, cfg.material.rupture_stretch)
        if not math.isfinite(hi):
            hi = 2.0 * c.lambda_m
        membrane, _ = design.batch()
        lock = float(np.ravel(membrane.loading.max_stretch(membrane.material))[0])
        hi = min(hi, 0.98 * lock)
        return c.lambda_min + 0.02 * (hi - c.lambda_min), hi
    if path == "cycle.lambda_min":
        return min(1.0, c.lambda_min), c.lambda_min + 0.5 * (c.lambda_m - c.lambda_min)
    if path == "cycle.phi_in":
        # the operating window at lambda_m: up to past the largest allowable priming voltage
        from .core.cycles import run_cycle
        from .core.margins import operating_window

        import itertools

        others = [o for o in others if o[0] != path]
        corners = list(itertools.product(*[(lo, hi) for _, lo, hi in others])) or [()]
        over = {p: np.array([c[k] for c in corners], float) for k, (p, _, _) in enumerate(others)}
        membrane, spec = design.batch(len(corners), over)
        result = run_cycle(membrane, spec, design.shape)
        tops = [operating_window(result, i).phi_in_max_V for i in range(len(corners))]
        tops = [t for t in tops if math.isfinite(t) and t > 0]
        if tops:
            return 0.02 * min(tops), 1.25 * max(tops)
    if path == "cycle.phi_out":
        if c.phi_in is not None:
            return 1.05 * c.phi_in, 20.0 * c.phi_in
        from .core.cycles import run_cycle

        membrane, spec = design.batch()  # no priming voltage: around the voltage of the edge at lambda_m
        v = float(run_cycle(membrane, spec, design.shape).voltage_V("c")[0])
        return 0.1 * v, 2.0 * v
    if path == "cycle.breakdown_safety":
        return 1.0, 3.0
    if path == "cycle.transverse_stretch":  # a pure-shear strip's width: from unstretched to wide
        return 1.0, max(4.0, 2.0 * values[path])
    if path == "cycle.min_stress":
        membrane, _ = design.batch()
        return 0.0, 0.2 * float(np.ravel(membrane.material.shear_modulus())[0])
    v = values[path]
    if not math.isfinite(v) or v == 0:
        raise ParameterError(lambda p: f"{path} has no value in the config to centre a default range on: give "
                             f"{p('start')} and {p('stop')}")
    return (0.5 * v, 2.0 * v) if v > 0 else (2.0 * v, 0.5 * v)


def make_axis(design: Design, name: str, start=None, stop=None, steps: int = 100, log: bool = False,
              axis: int = 1) -> Axis:
    """One axis of a sweep, the ``axis``-th of its grid (messages about a later one name its parameters so:
    ``start2``)."""
    n = "" if axis == 1 else str(axis)
    path = design.resolve(name)
    design.check_used(path, f"param{n}")
    lo, hi = default_range(design, path)
    if start is not None:
        lo = parse_value(design, path, start, f"start{n}")
    if stop is not None:
        hi = parse_value(design, path, stop, f"stop{n}")
    if steps < 2:
        raise ParameterError(lambda p: f"{p('steps' + n)}: need at least 2 points per axis, got {steps}")
    if steps > MOST_DESIGNS:  # (before the axis is built: a billion points are 8 GB)
        raise ParameterError(lambda p: f"{p('steps' + n)}: {steps} points are more than one sweep runs "
                             f"({MOST_DESIGNS})")
    if log:
        if lo <= 0 or hi <= 0:
            raise ParameterError(lambda p: f"{p('log' + n)}: a logarithmic range needs positive ends, got {lo:g} to "
                                 f"{hi:g} for {path}")
        values = np.geomspace(lo, hi, steps)
    else:
        values = np.linspace(lo, hi, steps)
    return Axis(path, values, log, design.parameters()[path].unit)


def check_axes(design: Design, axes: list[Axis], what=lambda p: "the sweep range") -> None:
    """Refuse a sweep (or a search box) whose range leaves the valid designs: validate the design at every
    corner. what: the range, worded (a function of the naming of parameters, as :class:`~degcli.errors.Words`)."""
    corners = [[]]
    for ax in axes:
        corners = [c + [(ax.path, v)] for c in corners for v in (ax.values[0], ax.values[-1])]
    for corner in corners:
        assignment = {p: float(v) for p, v in corner}
        try:
            design.replace(**assignment)
        except ConfigError as exc:
            where = ", ".join(f"{p} = {v:g}" for p, v in assignment.items())
            raise ParameterError(lambda p, exc=exc: f"{what(p)} leave{'s' if what(p).endswith('range') else ''} the valid "
                                 f"designs at {where}: {worded(exc.detail, p)}") from None


def grid_size(axes: list[Axis]) -> int:
    return int(np.prod([a.values.size for a in axes], dtype=np.int64))


def grid_chunk(axes: list[Axis], start: int, stop: int) -> dict[str, np.ndarray]:
    """The swept values of the designs start..stop-1 of the grid (first axis slowest), from their indices:
    a chunk is built without building the whole grid."""
    shape = tuple(a.values.size for a in axes)
    sub = np.unravel_index(np.arange(start, stop, dtype=np.int64), shape)
    return {a.path: a.values[k] for a, k in zip(axes, sub)}


#: the most designs one sweep runs, grid or sample (about a day of the elastic engine on two cores: beyond it a
#: count is a typo, STEPS for LOW)
MOST_DESIGNS = 10**8


def check_seed(seed) -> None:
    """ParameterError unless seed is a valid seed (of a sample, a search, a draw of uncertain inputs)."""
    if not (isinstance(seed, (int, np.integer)) and 0 <= seed < 2**32):
        raise ParameterError(lambda p: f"{p('seed')}: must be a whole number from 0 to {2**32 - 1}, got {seed!r}")


#: sampling methods of a box: scipy.stats.qmc's Latin hypercube and Sobol sequence, or plain random
SAMPLE_METHODS = ("lhs", "sobol", "random")


@dataclass
class Sample:
    """n designs sampled in the box of the axes (each axis from its first to its last value; log-uniform on
    a logarithmic axis), for sensitivity studies: ``method`` one of SAMPLE_METHODS, reproducible by
    ``seed``. The points are drawn once; chunks are slices of them."""

    axes: list
    size: int
    method: str = "lhs"
    seed: int = 0

    def __post_init__(self):
        from scipy.stats import qmc

        if self.method not in SAMPLE_METHODS:
            raise ParameterError(lambda p: f"{p('method')}: {self.method!r} is not one of {', '.join(SAMPLE_METHODS)}")
        if not 1 <= self.size <= MOST_DESIGNS:
            raise ParameterError(lambda p: f"{p('sample')}: need 1 to {MOST_DESIGNS} designs, got {self.size}")
        d = len(self.axes)
        if self.method == "lhs":
            u = qmc.LatinHypercube(d=d, seed=self.seed).random(self.size)
        elif self.method == "sobol":
            import warnings

            with warnings.catch_warnings():  # said in deg's words (warnings), not scipy's
                warnings.simplefilter("ignore", UserWarning)
                u = qmc.Sobol(d=d, scramble=True, seed=self.seed).random(self.size)
        else:
            u = np.random.default_rng(self.seed).random((self.size, d))
        self.points = {}
        for k, a in enumerate(self.axes):
            lo, hi = float(a.values[0]), float(a.values[-1])
            if a.log:
                self.points[a.path] = np.exp(np.log(lo) + u[:, k] * (np.log(hi) - np.log(lo)))
            else:
                self.points[a.path] = lo + u[:, k] * (hi - lo)

    def chunk(self, start: int, stop: int) -> dict:
        return {path: v[start:stop] for path, v in self.points.items()}

    def warnings(self) -> list[str]:
        """What the user should know about the sample."""
        n = self.size
        if self.method == "sobol" and n & (n - 1):
            lo = 1 << (n.bit_length() - 1)
            return [Words(lambda p: f"{p('sample')} {n}: a Sobol sample is balanced only at a power of 2 ({lo} or "
                          f"{2 * lo}); {n} points cover the box less evenly")]
        return []


def parse_axis_spec(design: Design, spec: str, default_steps: int) -> tuple:
    """An axis from ``NAME``, ``NAME=LOW..HIGH``, ``NAME=LOW..HIGH:STEPS`` or ``...:STEPS:log`` (units allowed
    in the bounds): (name, low, high, steps, log) for :func:`make_axis`."""
    name, eq, rest = spec.partition("=")
    name = name.strip()
    if not eq:
        return name, None, None, default_steps, False
    log = False
    parts = rest.rsplit(":", 2)
    if len(parts) >= 2 and parts[-1].strip().lower() == "log":
        log = True
        parts = parts[:-1]
    steps = default_steps
    if len(parts) >= 2 and parts[-1].strip().isdigit():
        steps = int(parts[-1])
        rng = ":".join(parts[:-1])
    else:
        rng = ":".join(parts)
    lo, sep, hi = rng.partition("..")
    if not sep or not lo.strip() or not hi.strip():
        raise ParameterError(lambda p: f"{p('param')}: {spec!r}: give NAME=LOW..HIGH[:STEPS[:log]] (e.g. lambda_m=1.5..5:200, "
                          "\"L3=0.2 mm..2 mm:50\")")
    return name, lo.strip(), hi.strip(), steps, log


#: the columns a streamed sweep keeps the best design of (within limits): the harvest per cycle, and the
#: average power of cycles run in time
BEST_COLUMNS = ("energy_J.harvested", "power_W")


@dataclass
class SweepSummary:
    """What a streamed sweep keeps while its rows go to the sinks: the number of designs, those within
    limits, per column of ``BEST_COLUMNS`` the sweep has the best design within limits (``bests``: column
    -> (index, value, row); ``best``, ``best_row``: the harvest's, ``best_power``, ``best_power_row``: the
    power's), and the rows at ``kept`` indices (a table's subsample)."""

    size: int
    kept: dict | None = None  # column -> values at the kept indices, in index order
    kept_index: np.ndarray | None = None
    within_limits: int = 0
    bests: dict = field(default_factory=dict)

    def add(self, part: "ChunkSummary") -> None:
        """Fold in a chunk's summary; chunks come in grid order, so the first best in grid order wins ties."""
        self.within_limits += part.within_limits
        for column, (j, value, row) in part.bests.items():
            if column not in self.bests or value > self.bests[column][1]:
                self.bests[column] = (part.start + j, value, row)
        for k, v in part.kept.items():
            self.kept.setdefault(k, []).append(v)

    def _best(self, column, k):
        return self.bests[column][k] if column in self.bests else None

    best = property(lambda self: self._best("energy_J.harvested", 0))
    best_row = property(lambda self: self._best("energy_J.harvested", 2))
    best_power = property(lambda self: self._best("power_W", 0))
    best_power_row = property(lambda self: self._best("power_W", 2))


@dataclass
class ChunkSummary:
    """The reduction of one chunk (computed where the chunk is): designs, those within limits, per column
    of ``BEST_COLUMNS`` the chunk has the best design within limits (column -> (index in the chunk, value,
    row)), and the rows at the kept indices."""

    start: int
    size: int
    within_limits: int
    bests: dict
    kept: dict


def row_of(cols: dict, i: int) -> dict:
    """Design i of a sweep's columns as a row (column -> a Python number or name)."""
    return {k: v[i].item() if hasattr(v[i], "item") else v[i] for k, v in cols.items()}


def summarise_chunk(cols: dict, start: int, keep: np.ndarray) -> ChunkSummary:
    """Reduce a chunk's columns (``keep``: indices in the whole sweep whose rows to keep)."""
    ok = cols["within_limits"]
    m = len(ok)
    bests = {}
    for column in BEST_COLUMNS:
        j = best_index(cols, column) if m and column in cols else None
        if j is not None:
            bests[column] = (j, float(cols[column][j]), row_of(cols, j))
    sel = keep[(keep >= start) & (keep < start + m)] - start
    kept = {k: v[sel] for k, v in cols.items()} if sel.size else {}
    return ChunkSummary(start, m, int(np.count_nonzero(ok)), bests, kept)


def run_chunk(design: Design, target, start: int, stop: int, envelope: bool = False) -> dict:
    """The summary columns of designs start..stop-1 of a grid (a list of axes) or a Sample: the unit of
    work of every runner (threads here, dask workers elsewhere)."""
    from .core.batch import summarise
    from .core.cycles import run_cycle

    overrides = target.chunk(start, stop) if isinstance(target, Sample) else grid_chunk(target, start, stop)
    membrane, spec = design.batch(stop - start, overrides)
    return {**overrides, **summarise(run_cycle(membrane, spec, design.shape), envelope)}


def run_task(design: Design, target, start: int, stop: int, keep: np.ndarray, parts=(), rows: bool = True,
             envelope: bool = False):
    """One chunk, computed, reduced and written where it runs: each ``parts`` entry (path, format, metadata)
    gets the chunk as a part file (:func:`degcli.sinks.write_part`). Returns (ChunkSummary, the columns
    when ``rows``, else None): with ``rows=False`` nothing but the summary travels back."""
    cols = run_chunk(design, target, start, stop, envelope)
    if parts:
        from .sinks import write_part

        for path, fmt, meta in parts:
            write_part(path, cols, fmt, meta)
    return summarise_chunk(cols, start, keep), (cols if rows else None)


#: how long a --scheduler ADDRESS is tried before the sweep gives up on it [s]
CONNECT_TIMEOUT_S = 3.0


class DaskRunner:
    """Runs the chunks of a sweep on dask.distributed: ``"dask"`` starts a local cluster of threads,
    ``"tcp://HOST:8786"`` (or any address) connects to a running scheduler, or give a ``Client``. Results
    come back in grid order through a bounded window, so the client holds a few chunks at a time; the
    numbers are those of the built-in runner, bit for bit (each design depends on itself alone)."""

    def __init__(self, scheduler):
        try:
            from dask.distributed import Client
        except ImportError:
            raise ParameterError(lambda p: f"{p('scheduler')}: running on dask needs dask.distributed: pip install -e \".[scale]\" "
                              "(or pip install \"dask[distributed]\")") from None
        self._own = not hasattr(scheduler, "submit")
        if not self._own:
            self.client = scheduler
        elif scheduler == "dask":
            self.client = Client(processes=False, dashboard_address=None)
        else:
            try:
                self.client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ParameterError(lambda p, exc=exc: f"{p('scheduler')}: cannot reach the dask scheduler at {scheduler} ({exc})") from None

    def window(self) -> int:
        workers = self.client.scheduler_info().get("workers", {})
        return max(2, 2 * sum(w.get("nthreads", 1) for w in workers.values()))

    def prepare(self, design, target):
        """Send the design and the grid (or sample) to the workers once."""
        # a key of its own (hash=False): an earlier sweep releasing the same data must not cancel these
        self._shared = self.client.scatter([design, target], broadcast=True, hash=False)

    def submit(self, *args):
        return self.client.submit(run_task, *self._shared, *args, pure=False)

    def close(self):
        import logging

        # chunks cancelled by an interruption are logged by each worker: not for the user
        logging.getLogger("distributed.worker.state_machine").setLevel(logging.ERROR)
        if self._own:
            self.client.close()


def _process_pool(workers: int):
    """A pool of ``workers`` processes for chunks of cycles in time (forked where the platform allows: no
    second import), whose workers leave Ctrl-C and SIGTERM to this process (it stops the sweep and lets the
    running chunks finish their part, as with threads)."""
    import multiprocessing
    import sys
    from concurrent.futures import ProcessPoolExecutor

    from .core.engines import engine

    method = "fork" if sys.platform.startswith("linux") else None
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context(method),
                               initializer=_worker_start, initargs=(engine(),))


def _worker_start(engine_name: str):
    """A worker process: the engine of the process that started it, and Ctrl-C and SIGTERM left to that one."""
    import signal

    os.environ["DEG_ENGINE"] = engine_name
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def stream_sweep(design: Design, axes: list[Axis], sinks=(), keep=(), chunk: int | None = None,
                 workers: int | None = None, progress=None, scheduler=None, envelope: bool = False) -> SweepSummary:
    """Run every design of the grid (a list of axes) or of a :class:`Sample` in chunks of ``chunk`` designs,
    and hand each chunk's columns (the swept values, then the shape's summary columns, see ``core.batch``)
    to every sink (``sink.write(columns)``, in grid order). Memory stays bounded by the chunks in flight,
    whatever the size of the sweep. keep: the indices whose rows the summary keeps. The chunks run on a
    thread pool of ``workers`` threads (elastic cycles: numpy's work releases the GIL), on ``workers``
    processes for cycles in time, whose time steps hold it (default every core, when there are two chunks
    or more), or on dask (``scheduler``: "dask", an address, or a Client; see :class:`DaskRunner`).
    envelope: also the envelope and the fraction of it (``core.batch.summarise``).

    Each chunk is reduced where it is computed, and a file sink (``sinks.FileSink``) is written there too,
    one whole part per chunk, so when no other sink needs the rows only the chunk's summary comes back. The
    chunks a resumed file sink has finished (``FileSink.begin``) are read back from it, not computed."""
    from collections import deque
    from concurrent.futures import ThreadPoolExecutor

    from .core.batch import chunking

    plan = axes if isinstance(axes, Sample) else None
    axes = plan.axes if plan is not None else axes
    check_axes(design, axes)
    n = plan.size if plan is not None else grid_size(axes)
    in_time_here = design.runs_in_time and scheduler is None  # on processes: every core unless told
    chunk, workers = chunking(design.runs_in_time, chunk, (workers or os.cpu_count()) if in_time_here else workers)
    keep = np.unique(np.asarray(keep, dtype=np.int64))
    summary = SweepSummary(n, kept={}, kept_index=keep)
    target = plan if plan is not None else axes
    remote = [s for s in sinks if hasattr(s, "part_path")]  # file sinks: written by the task, where it runs
    local = [s for s in sinks if s not in remote]
    # a resumed sweep: the chunks every file sink has finished are read back, not computed
    finished = set.intersection(*(s.begin(chunk, n) for s in remote)) if remote else set()

    def args(start):
        stop = min(start + chunk, n)
        parts = [(s.part_path(start // chunk), s.stage_format, s.metadata) for s in remote]
        return (design, target, start, stop, keep[(keep >= start) & (keep < stop)], parts, bool(local), envelope)

    def read_back(start):
        cols = remote[0].read_part(start // chunk)
        return _Ready((summarise_chunk(cols, start, keep), cols))

    done = 0
    if scheduler is not None:
        runner = DaskRunner(scheduler)
        compute, window, close = ((lambda st: runner.submit(*args(st)[2:])), runner.window(), runner.close)
        runner.prepare(design, target)
    else:
        # one chunk to compute: on a thread here, no processes to start
        processes = in_time_here and workers > 1 and math.ceil(n / chunk) - len(finished) > 1
        pool = _process_pool(workers) if processes else ThreadPoolExecutor(max_workers=workers)
        # a thread runs each chunk in the caller's context (the engine chosen there); a process is told it
        if processes:
            compute = lambda st: pool.submit(run_task, *args(st))  # noqa: E731
        else:
            compute = lambda st: pool.submit(contextvars.copy_context().run, run_task, *args(st))  # noqa: E731
        window = 2 * workers

        def close():  # interrupted: the chunks not started are dropped, those running finish their part
            pool.shutdown(wait=True, cancel_futures=True)

    def submit(start):
        return (start // chunk in finished), (read_back(start) if start // chunk in finished else compute(start))

    try:
        pending = deque()
        starts = iter(range(0, n, chunk))
        for start in starts:  # a bounded window of chunks in flight
            pending.append(submit(start))
            if len(pending) >= window:
                break
        while pending:
            resumed, future = pending.popleft()
            part, cols = future.result()
            nxt = next(starts, None)
            if nxt is not None:
                pending.append(submit(nxt))
            for sink in local:
                sink.write(cols)
            for sink in remote:
                sink.add_part(part.size, resumed)
            summary.add(part)
            done += part.size
            if progress is not None:
                progress(done)
    finally:
        close()
    summary.kept = {k: np.concatenate(v) for k, v in summary.kept.items()}
    return summary


class _Ready:
    """A result at hand, shaped like a future."""

    def __init__(self, value):
        self._value = value

    def result(self):
        return self._value


class MemorySink:
    """Collects every row of a sweep in memory (for small sweeps: the API, tables, figures, JSON)."""

    def __init__(self):
        self.parts: dict[str, list] = {}

    def write(self, cols):
        for k, v in cols.items():
            self.parts.setdefault(k, []).append(np.asarray(v))

    def columns(self) -> dict[str, np.ndarray]:
        return {k: np.concatenate(v) for k, v in self.parts.items()}


def run_sweep(design: Design, axes: list[Axis], progress=None) -> dict[str, np.ndarray]:
    """Every design of the grid (first axis slowest), flattened: the swept values, then the summary
    columns of the design's cycle shape (see ``core.batch``), in memory."""
    sink = MemorySink()
    stream_sweep(design, axes, [sink], progress=progress)
    return sink.columns()


def spread_indices(n: int, rows: int) -> list[int]:
    """``rows`` indices of n spread evenly from the first to the last (every index when n <= rows)."""
    if n <= rows:
        return list(range(n))
    return sorted(set(np.linspace(0, n - 1, rows).round().astype(int).tolist()))


def best_index(columns: dict[str, np.ndarray], column: str = "energy_J.harvested") -> int | None:
    """The design with the largest ``column`` (the energy harvested per cycle; ``power_W`` for the best
    power of cycles run in time) among those within limits (None when none is)."""
    h = columns[column]
    ok = columns["within_limits"] & np.isfinite(h)
    if not ok.any():
        return None
    return int(np.argmax(np.where(ok, h, -np.inf)))

"""Where the rows of a streamed sweep go: a Parquet file (one row group per chunk, the sweep's parameters
and units in the file's metadata) or a CSV file, written through pyarrow as the chunks arrive; or, when
the chunks run on other processes or machines (dask), a *partitioned* dataset: a folder of that name
holding one part file per chunk, each written by the worker that computed it, and ``_sweep.json`` (the
metadata). pyarrow, pandas, dask and :func:`read_sweep` read such a folder as one table.

pyarrow is an optional extra (``pip install -e ".[scale]"``); it is imported only here. Output is written
atomically (``degcli.files``): a failed sweep leaves nothing behind; an interrupted one leaves its finished
chunks in a work folder beside the output, and goes on from them with ``resume`` (``deg sweep --resume``).
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import tempfile
from pathlib import Path

import numpy as np

from .config import ConfigError
from .errors import Interrupted, ParameterError
from .files import umask

FORMATS = {".parquet": "parquet", ".csv": "csv"}

#: the file that marks a folder as a partitioned sweep written by deg, and holds its metadata
PARTS_META = "_sweep.json"


def is_partitioned(path: Path) -> bool:
    """Whether ``path`` is a partitioned sweep (a folder deg wrote)."""
    return Path(path).is_dir() and (Path(path) / PARTS_META).is_file()


def require_pyarrow(parameter: str = "out_data"):
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise ParameterError(lambda p: f"{p(parameter)}: writing Parquet needs pyarrow: pip install -e \".[scale]\" "
                             "(or pip install pyarrow)") from None


def _table(cols: dict):
    import pyarrow as pa

    arrays = {}
    for k, v in cols.items():
        v = np.asarray(v)
        arrays[k] = pa.array(v.astype(str) if v.dtype == object else v)
    return pa.table(arrays)


def _writer_for(path, fmt: str, schema):
    if fmt == "parquet":
        import pyarrow.parquet as pq

        return pq.ParquetWriter(path, schema, compression="snappy")
    import pyarrow.csv as pcsv

    return pcsv.CSVWriter(path, schema)


def _with_metadata(table, metadata: dict):
    return table.replace_schema_metadata({f"deg.{k}": json.dumps(v) for k, v in metadata.items()})


def write_part(path: str, cols: dict, fmt: str, metadata: dict) -> int:
    """Write one chunk's columns as a complete part file (what a worker does); returns its rows. The part
    appears whole or not at all (written beside, then renamed), so a killed sweep leaves only whole chunks."""
    import uuid

    table = _with_metadata(_table(cols), metadata)
    tmp = f"{path}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp"  # its own: no other process renames it into place
    if fmt == STAGE_FORMAT:
        import pyarrow as pa

        with pa.OSFile(tmp, "wb") as sink, pa.ipc.new_file(sink, table.schema) as writer:
            writer.write_table(table)
    else:
        with _writer_for(tmp, fmt, table.schema) as writer:
            writer.write_table(table)
    _fsync(tmp)  # on the disk before it counts as finished: a lost machine leaves whole parts or none
    os.replace(tmp, path)
    return table.num_rows


def _fsync(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _part_whole(path: Path, fmt: str) -> bool:
    """Whether a finished part reads as a whole file (its footer, or a CSV's last line, is there)."""
    try:
        if fmt == STAGE_FORMAT:
            import pyarrow as pa

            with pa.memory_map(str(path)) as source:
                pa.ipc.open_file(source)
        elif fmt == "parquet":
            import pyarrow.parquet as pq

            pq.read_metadata(path)
        else:
            with open(path, "rb") as fh:
                fh.seek(0, os.SEEK_END)
                if fh.tell() == 0:
                    return False
                fh.seek(-1, os.SEEK_END)
                return fh.read(1) == b"\n"
        return True
    except Exception:  # pyarrow raises several kinds for a truncated file
        return False


def _read_part(path: Path, fmt: str):
    import pyarrow as pa

    if fmt == STAGE_FORMAT:
        with pa.memory_map(str(path)) as source:
            return pa.ipc.open_file(source).read_all()
    if fmt == "parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path)
    import pyarrow.csv as pcsv

    return pcsv.read_csv(path)


#: how the chunks of a single-file sweep are kept until it completes: Arrow IPC, written and read back at
#: the speed of the disk; the Parquet or CSV file is written from them once, at the end
STAGE_FORMAT = "arrow"
#: what a sweep's work folder records about the sweep, so that only the same sweep resumes in it
RESUME_FILE = "_resume.json"


def work_folder(path: Path) -> Path:
    """Where a streamed sweep to ``path`` keeps its finished chunks until it completes (a hidden folder beside
    it): what an interrupted sweep leaves, and what ``--resume`` goes on from."""
    path = Path(path)
    return path.parent / f".{path.name}.partial"


def interrupted_sweep(path: Path) -> dict | None:
    """What the work folder of an interrupted sweep to ``path`` holds (its record, with ``done``: the designs
    in its finished chunks, and ``running``: another deg is writing it now), or None when there is none."""
    work = work_folder(path)
    if not work.exists():
        return None
    running = False
    try:
        os.close(_lock_folder(work))
    except ConfigError:
        running = True
    except (OSError, TypeError):  # unreadable, or no locks on this platform
        pass
    try:
        record = json.loads((work / RESUME_FILE).read_text())
    except (OSError, ValueError):
        return {"designs": None, "done": 0, "running": running}
    fmt = record.get("stage_format", "")
    chunk, n = record.get("chunk", 0), record.get("designs", 0)
    done = sum(min(chunk, n - i * chunk) for i in _finished(work, fmt))
    return {**record, "done": done, "running": running}


def _finished(work: Path, fmt: str) -> list[int]:
    out = []
    for f in work.glob(f"part-*.{fmt}"):
        try:
            out.append(int(f.name[len("part-"):-len(f".{fmt}")]))
        except ValueError:
            pass
    return sorted(out)


class Resumed(ParameterError):
    """A resume refused: the work folder holds another sweep."""


class FileSink:
    """A sink writing a sweep's rows to ``path`` (.parquet or .csv, by its suffix); use it as a context
    manager: the output appears, complete, when the block ends without an error.

    Every chunk is written where it is computed, as a whole part file (:func:`write_part` at
    ``part_path(i)``), into the sweep's work folder (:func:`work_folder`), which records what sweep it is.
    parts=False: one file, written from the parts at the end (a Parquet row group per chunk).
    parts=True: a folder named ``path`` with one part file per chunk, each written by whoever computed the
    chunk, so no process gathers every row; the work folder must be on a file system the workers share.
    An existing partitioned sweep at ``path`` is replaced (the command line asks first); any other folder
    is refused.

    Interrupted (KeyboardInterrupt, or :class:`~degcli.errors.Interrupted`), the block leaves the finished
    chunks in the work folder; ``resume=True`` goes on from them (:meth:`begin` refuses another sweep's),
    and the output is the same, byte for byte, as an uninterrupted run's. Any other error removes a new
    sweep's chunks and keeps a resumed one's. Without ``resume`` a work folder is started over.
    """

    def __init__(self, path: Path, metadata: dict | None = None, parts: bool = False, resume: bool = False,
                 identity: dict | None = None):
        self.path = Path(path)
        fmt = FORMATS.get(self.path.suffix.lower())
        if fmt is None:
            raise ParameterError(lambda p: f"{p('out_data')}: {self.path.name}: give a .parquet or .csv file")
        require_pyarrow()
        if self.path.is_dir() and not (parts and is_partitioned(self.path)):
            what = "a partitioned sweep (a folder)" if is_partitioned(self.path) else "a folder"
            raise ParameterError(lambda p: f"{p('out_data')}: {self.path} is {what}; give another name or remove it")
        self.format = fmt
        self.parts = parts
        self.stage_format = fmt if parts else STAGE_FORMAT
        self.metadata = metadata or {}
        self.resume = resume
        #: what else a resume must match (the config as parsed, deg's version); see :func:`sweep_identity`
        self.identity = identity or {}
        self.work = work_folder(self.path)
        self._lock = None
        self._fresh = False  # the work folder is this run's alone (an error removes it; a resumed one is kept)
        self.rows = 0
        self.part_count = 0
        self.resumed_rows = 0

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fresh = not self.work.exists()
        self.work.mkdir(exist_ok=True)
        self._lock = _lock_folder(self.work)  # first: another deg writing this sweep is not disturbed
        if not self.resume and not self._fresh:  # started over: the folder (and its lock) kept, emptied
            for f in self.work.iterdir():
                shutil.rmtree(f) if f.is_dir() else f.unlink()
            self._fresh = True
        return self

    def begin(self, chunk: int, designs: int) -> set[int]:
        """Record the sweep (its chunking too) in the work folder; returns the chunks already finished there
        (none unless resuming). Raises :class:`Resumed` when the folder holds another sweep's chunks."""
        record = {"deg": _deg_version(), **self.identity, "metadata": self.metadata, "format": self.format,
                  "parts": self.parts, "stage_format": self.stage_format, "chunk": int(chunk),
                  "designs": int(designs)}
        record = json.loads(json.dumps(record))  # as it reads back
        path = self.work / RESUME_FILE
        old = None
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except ValueError:
                old = {}
        finished = _finished(self.work, self.stage_format)
        if finished and old is None:
            raise Resumed(lambda p: f"{p('resume')}: {self.work} holds chunks with no record of their sweep; run "
                          f"without {p('resume')} (and with {p('force')}) to start over")
        if old is not None and old != record and finished:
            changed = next((k for k in ("deg", "config", "metadata", "format", "parts", "chunk", "designs")
                            if old.get(k) != record.get(k)), "record")
            what = {"deg": f"deg {old.get('deg')} (this is {record['deg']})", "config": "another config",
                    "metadata": "another grid or sample", "format": "another format",
                    "parts": "another layout (a scheduler)", "chunk": "another chunk size",
                    "designs": "another number of designs"}.get(changed, "another sweep")
            raise Resumed(lambda p: f"{p('resume')}: the interrupted sweep in {self.work} was run with {what}; run "
                          f"without {p('resume')} (and with {p('force')}) to start over")
        for stray in self.work.glob("*.tmp"):  # a part a killed run was writing
            stray.unlink(missing_ok=True)
        for i in list(finished):  # a part cut short by a lost machine: computed again
            part = Path(self.part_path(i))
            if not _part_whole(part, self.stage_format):
                part.unlink(missing_ok=True)
                finished.remove(i)
        if old != record:
            (self.work / f"{RESUME_FILE}.tmp").write_text(json.dumps(record, indent=1))
            os.replace(self.work / f"{RESUME_FILE}.tmp", path)
        return set(finished)

    def part_path(self, index: int) -> str:
        """Where part ``index`` (the chunk's number in grid order) goes: an absolute path, for workers."""
        return str(self.work.resolve() / f"part-{index:06d}.{self.stage_format}")

    def read_part(self, index: int) -> dict:
        """The columns of a finished part (numpy arrays; text as objects)."""
        table = _read_part(Path(self.part_path(index)), self.stage_format)
        return {name: table.column(name).to_numpy() for name in table.column_names}

    def add_part(self, rows: int, resumed: bool = False):
        """Count a part (written by a worker, or found finished when resuming)."""
        self.rows += rows
        self.part_count += 1
        if resumed:
            self.resumed_rows += rows

    def __exit__(self, exc_type, exc, tb):
        try:
            if exc_type is None:
                self._finish()
            elif not issubclass(exc_type, (KeyboardInterrupt, Interrupted)) and self._fresh:
                shutil.rmtree(self.work, ignore_errors=True)  # an error in a new sweep: nothing of it is kept
        finally:
            if self._lock is not None:
                os.close(self._lock)
                self._lock = None
        return False

    def _finish(self):
        indices = _finished(self.work, self.stage_format)
        if not self.parts:
            # the file is put together inside the work folder (a kill leaves nothing beside the output), then
            # renamed onto the output
            target = self.path.resolve() if self.path.is_symlink() else self.path
            # put together inside the work folder (a kill leaves nothing beside the output), unless the output
            # is on another file system (a symlink to it): then beside it, to be renamed there
            same = os.stat(self.work).st_dev == os.stat(target.parent).st_dev
            tmp = self.work / "_combined.tmp" if same else target.parent / f".{target.name}.{os.getpid()}.tmp"
            try:
                writer = None
                for i in indices:
                    table = _read_part(Path(self.part_path(i)), self.stage_format)
                    table = table.replace_schema_metadata(
                        _with_metadata(table, self.metadata).schema.metadata if self.format == "parquet" else None)
                    if writer is None:
                        writer = _writer_for(str(tmp), self.format, table.schema)
                    writer.write_table(table)
                if writer is not None:
                    writer.close()
                os.chmod(tmp, stat.S_IMODE(target.stat().st_mode) if target.exists() else 0o666 & ~umask())
                _fsync(str(tmp))
                os.replace(tmp, target)
            except BaseException:  # interrupted while putting it together: the parts stay, the half file goes
                tmp.unlink(missing_ok=True)
                raise
            shutil.rmtree(self.work, ignore_errors=True)
            return
        (self.work / RESUME_FILE).unlink(missing_ok=True)
        (self.work / PARTS_META).write_text(json.dumps(
            {**self.metadata, "format": self.format, "rows": self.rows, "parts": len(indices)}, indent=1))
        os.chmod(self.work, 0o777 & ~umask())
        old = None
        if self.path.is_symlink() or self.path.is_file():
            self.path.unlink()
        elif self.path.is_dir():  # a partitioned sweep (checked on creation): moved aside, then removed
            old = Path(tempfile.mkdtemp(prefix=f".{self.path.name}-old-", dir=self.path.parent))
            os.replace(self.path, old / "x")
        os.replace(self.work, self.path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def _lock_folder(folder: Path):
    """Hold an exclusive advisory lock on ``folder`` (an fd, closed to release it): two sweeps to one output
    do not share its work folder. None where the platform has no ``fcntl``."""
    try:
        import fcntl
    except ImportError:
        return None
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise ParameterError(lambda p: f"{p('out_data')}: another deg is writing this sweep ({folder})") from None
    return fd


def _deg_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("deg")  # the distribution's name (pyproject.toml); the package is degcli
    except PackageNotFoundError:
        from . import __version__

        return __version__


def sweep_identity(design) -> dict:
    """What a resumed sweep must share with the interrupted one besides its grid: the config as parsed (SI
    values; comments and formatting aside)."""
    import hashlib

    text = json.dumps(design.config.model_dump(mode="json"), sort_keys=True)
    return {"config": hashlib.sha256(text.encode("utf-8")).hexdigest()}


def sweep_metadata(design, target) -> dict:
    """What a sweep's file records about it: the config, the cycle shape, each swept parameter (its SI
    unit, points on the grid, spacing and range) and, for a sample (:class:`~degcli.sweeps.Sample`), how it
    was drawn (``sample``: method, seed, designs; None for a grid)."""
    axes = getattr(target, "axes", target)
    sample = getattr(target, "method", None)
    return {"config": design.name, "source": design.source, "shape": design.shape,
            "parameters": [{"path": a.path, "unit": a.unit, "points": int(a.values.size), "log": bool(a.log),
                            "from": float(a.values[0]), "to": float(a.values[-1])} for a in axes],
            "sample": None if sample is None else {"method": target.method, "seed": int(target.seed),
                                                   "designs": int(target.size)}}


def read_sweep(path: Path):
    """(pyarrow Table, metadata dict) of a sweep's output: a Parquet file, a CSV file (no metadata) or a
    partitioned sweep (a folder of parts, in grid order)."""
    require_pyarrow("read_sweep")
    import pyarrow as pa
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    path = Path(path)
    if is_partitioned(path):
        meta = json.loads((path / PARTS_META).read_text())
        fmt = meta.pop("format")
        meta.pop("rows", None), meta.pop("parts", None)
        files = sorted(path.glob(f"part-*.{fmt}"))
        read = pq.read_table if fmt == "parquet" else pcsv.read_csv
        tables = [read(f) for f in files]
        # CSV parts are typed on their own (a part of whole numbers reads as int64, of empty cells as null):
        # promoted to one schema
        table = pa.concat_tables(tables, promote_options="permissive") if tables else pa.table({})
        return table.replace_schema_metadata(None), meta
    if path.suffix.lower() == ".csv":
        return pcsv.read_csv(path), {}
    table = pq.read_table(path)
    meta = {k.decode().removeprefix("deg."): json.loads(v) for k, v in (table.schema.metadata or {}).items()
            if k.decode().startswith("deg.")}
    return table, meta

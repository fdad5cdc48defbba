"""Where the rows of a streamed sweep go: a Parquet file (one row group per chunk, the sweep's parameters
and units in the file's metadata) or a CSV file, written through pyarrow as the chunks arrive.

pyarrow is an optional extra (``pip install -e ".[scale]"``); it is imported only here. Files are written
atomically (``degcli.files``): a failed sweep leaves nothing behind.
"""

from __future__ import annotations

import json
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from .config import ConfigError
from .files import atomic_path

FORMATS = {".parquet": "parquet", ".csv": "csv"}


def require_pyarrow(option: str = "--out-data"):
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise ConfigError(f"{option}: writing Parquet needs pyarrow: pip install -e \".[scale]\" "
                          "(or pip install pyarrow)") from None


def _table(cols: dict):
    import pyarrow as pa

    arrays = {}
    for k, v in cols.items():
        v = np.asarray(v)
        arrays[k] = pa.array(v.astype(str) if v.dtype == object else v)
    return pa.table(arrays)


class FileSink:
    """A sink writing a sweep's rows to ``path`` (.parquet or .csv, by its suffix); use it as a context
    manager: the file appears, complete, when the block ends without an error."""

    def __init__(self, path: Path, metadata: dict | None = None):
        self.path = Path(path)
        fmt = FORMATS.get(self.path.suffix.lower())
        if fmt is None:
            raise ConfigError(f"--out-data: {self.path.name}: give a .parquet or .csv file")
        require_pyarrow()
        self.format = fmt
        self.metadata = metadata or {}
        self._stack = ExitStack()
        self._writer = None
        self.rows = 0

    def __enter__(self):
        self._tmp = self._stack.enter_context(atomic_path(self.path))
        return self

    def write(self, cols: dict):
        table = _table(cols)
        if self._writer is None:
            meta = {f"deg.{k}": json.dumps(v) for k, v in self.metadata.items()}
            table = table.replace_schema_metadata(meta)
            if self.format == "parquet":
                import pyarrow.parquet as pq

                self._writer = pq.ParquetWriter(self._tmp, table.schema, compression="snappy")
            else:
                import pyarrow.csv as pcsv

                self._writer = pcsv.CSVWriter(self._tmp, table.schema)
        else:
            table = table.replace_schema_metadata(self._writer.schema.metadata if self.format == "parquet" else None)
        self._writer.write_table(table)
        self.rows += table.num_rows

    def __exit__(self, exc_type, exc, tb):
        if self._writer is not None:
            self._writer.close()
        return self._stack.__exit__(exc_type, exc, tb)


def sweep_metadata(design, axes) -> dict:
    """What a sweep's file records about it: the config, the shape and each swept parameter."""
    return {"config": design.name, "source": design.source, "shape": design.shape,
            "parameters": [{"path": a.path, "unit": a.unit, "points": int(a.values.size), "log": bool(a.log),
                            "from": float(a.values[0]), "to": float(a.values[-1])} for a in axes]}


def read_sweep(path: Path):
    """(pyarrow Table, metadata dict) of a sweep's Parquet file."""
    require_pyarrow("read_sweep")
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = {k.decode().removeprefix("deg."): json.loads(v) for k, v in (table.schema.metadata or {}).items()
            if k.decode().startswith("deg.")}
    return table, meta

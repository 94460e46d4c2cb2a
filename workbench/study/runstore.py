"""A long run's output rows on disk: Parquet row groups written as the output is assembled, read
back by column (``simulate.Run`` of a streamed run).

Why: a run keeps 56 float64 per output row (the table's 23 columns and the arrays of formula
(1): G, b_drag, the two attitude matrices, the Sun in body axes), 448 B; a year at 10-s steps is
3.2 million rows, 1.4 GB, and the table built from them at once doubled that.  Streamed, only
the output times (8 B per row) stay in memory; a consumer reads the columns it needs (Parquet
is columnar), or the rows a row group at a time (``iter_rows``).

The file is ordinary Parquet (pyarrow, one float64 column per quantity: ``t_s``, the table's
columns, ``G_11`` … ``G_33``, ``b_drag_1`` …), readable by ``pandas.read_parquet``.  A
temporary store (no path given) lives in its own folder, removed when the store is collected
or the process exits.
"""
from __future__ import annotations

import shutil
import tempfile
import weakref
from pathlib import Path

import numpy as np

# the per-row arrays of a run and their shapes (simulate.Run's fields)
ARRAY_SHAPES = {"G": (3, 3), "b_drag": (3,), "dcm_GB": (3, 3), "dcm_OB": (3, 3), "s_B": (3,)}
ROW_GROUP_ROWS = 32768   # rows per row group: ~15 MB of assembled output in memory at a time


def array_columns(name: str) -> list[str]:
    """The file's columns of array ``name``, row-major: G → G_11, G_12, …, G_33."""
    shape = ARRAY_SHAPES[name]
    if len(shape) == 1:
        return [f"{name}_{i + 1}" for i in range(shape[0])]
    return [f"{name}_{i + 1}{j + 1}" for i in range(shape[0]) for j in range(shape[1])]


class RowWriter:
    """Appends row groups to a Parquet file; ``close()`` returns the ``RowStore`` reading it."""

    def __init__(self, path: Path | None = None):
        self._tmpdir = None
        if path is None:
            self._tmpdir = Path(tempfile.mkdtemp(prefix="workbench-run-"))
            path = self._tmpdir / "rows.parquet"
        self.path = Path(path)
        self._writer = None
        self._t = []

    def write(self, t_s, columns: dict[str, np.ndarray], arrays: dict[str, np.ndarray]):
        """One row group: t_s (n,), the table's columns {name: (n,)}, the arrays {name: (n, ...)}."""
        names, data = ["t_s"], [np.asarray(t_s, np.float64)]
        for k, v in columns.items():
            names.append(k)
            data.append(v)
        for k, a in arrays.items():
            flat = a.reshape(len(a), -1)
            for j, c in enumerate(array_columns(k)):
                names.append(c)
                data.append(flat[:, j])
        import pyarrow as pa          # here: importing it costs ~0.2 s that short runs never need
        import pyarrow.parquet as pq
        table = pa.Table.from_arrays([pa.array(np.ascontiguousarray(d, np.float64)) for d in data], names=names)
        if self._writer is None:
            self._writer = pq.ParquetWriter(self.path, table.schema, compression="none",
                                            use_dictionary=False, write_statistics=False)
        self._writer.write_table(table, row_group_size=len(table))
        self._t.append(np.array(t_s, np.float64))

    def close(self) -> "RowStore":
        if self._writer is not None:
            self._writer.close()
        t = np.concatenate(self._t) if self._t else np.empty(0)
        return RowStore(self.path, t, self._tmpdir)

    def discard(self):
        """Close and remove what was written (a run that failed)."""
        if self._writer is not None:
            self._writer.close()
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
        else:
            self.path.unlink(missing_ok=True)


class RowStore:
    """Reads a run's rows back: whole columns (``read``, ``array``) or a row group at a time."""

    def __init__(self, path: Path, t_s: np.ndarray, tmpdir: Path | None = None):
        self.path = Path(path)
        import pyarrow.parquet as pq
        self.t_s = t_s
        self._file = pq.ParquetFile(self.path)
        meta = self._file.metadata
        sizes = [meta.row_group(i).num_rows for i in range(meta.num_row_groups)]
        self.bounds = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        if tmpdir is not None:   # removed with the store (or at exit)
            self._cleanup = weakref.finalize(self, shutil.rmtree, str(tmpdir), True)

    def __reduce__(self):
        raise TypeError("a streamed Run's rows are in a local file; read what you need "
                        "(run.columns, run.b_at, …) before sending it to another process")

    @property
    def n_rows(self) -> int:
        return int(self.bounds[-1])

    def read(self, names, start: int = 0, stop: int | None = None) -> np.ndarray:
        """(stop − start, len(names)) float64: the columns ``names`` over rows start..stop."""
        stop = self.n_rows if stop is None else stop
        out = np.empty((max(stop - start, 0), len(names)))
        for g in range(len(self.bounds) - 1):
            a, b = int(self.bounds[g]), int(self.bounds[g + 1])
            lo, hi = max(a, start), min(b, stop)
            if lo >= hi:
                continue
            table = self._file.read_row_group(g, columns=list(names))
            for k, name in enumerate(names):
                out[lo - start:hi - start, k] = table.column(name).to_numpy()[lo - a:hi - a]
        return out

    def array(self, name: str, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Array ``name`` of ``ARRAY_SHAPES`` over rows start..stop: (n, *shape)."""
        flat = self.read(array_columns(name), start, stop)
        return flat.reshape((len(flat),) + ARRAY_SHAPES[name])

    def row_groups(self):
        """(start, stop) of each row group."""
        return [(int(a), int(b)) for a, b in zip(self.bounds[:-1], self.bounds[1:])]

"""Result files of a run: the time series, the meaning of its columns, the summary.

Every kind of run (onshore, platform, coupled, system) writes its files through this
module; :class:`TimeSeriesWriter` is the one place that opens, appends to and closes a
time-series file, block by block while the run goes on:

``timeseries.parquet`` (``output.timeseries: parquet``, the default)
    A Parquet dataset: a directory of part files ``part-000000.parquet`` ... of
    ``output.block_rows`` samples each (the last one shorter), float64, one column per
    quantity, the unit and meaning of each column in its field metadata. A part is
    written row group by row group (:data:`ROW_GROUP_ROWS` samples) under a hidden
    temporary name and renamed when complete, so a run that is killed leaves a readable
    dataset up to its last complete block, and the writer holds a row group (and the
    copy of the one being written), not a block. The row groups are encoded, compressed
    and written by a background thread, one at a time, while the run goes on (pyarrow
    and the master's compiled loop release the GIL, so this takes the run no time on a
    second CPU); an error of the writing is raised by the next row group or by closing.
    Read it with
    :func:`load_run`, ``pandas.read_parquet(path)`` or ``pyarrow.parquet.read_table(path)``.
``timeseries.csv`` (``csv``)
    One header row of column names that carry their unit as a suffix (``t_s``,
    ``tether_force_N``, ``phi_rad``, ``surge_rate_m_s`` ...), then one row per recorded
    sample, comma separated, ``digits`` significant digits, appended block by block to a
    hidden temporary file beside it (``.timeseries.*.partial.csv``) that is renamed to
    ``timeseries.csv`` when the writer is closed, also after a failure or an interruption
    (a process killed outright leaves only the temporary file). Read it with
    ``numpy.genfromtxt(path, delimiter=",", names=True)`` or ``pandas.read_csv(path)``.
``timeseries.npz`` (``npz``)
    The same table as arrays ``data`` (float32) and ``columns``, compressed, e.g. for
    sweeps; written at the end of the run (the run is held in memory until then).
    With ``none`` nothing is written, except for a failed run (then as npz).
``columns.json``
    Every column of the time series, in file order: ``{name: {"unit": ..., "description":
    ...}}`` (unit ``-`` for a dimensionless column).
``summary.json``
    The run's summary, written once by :func:`write_summary`, after the time series and
    the plots: ``status`` ``ok`` or ``ok_with_events`` (the metrics, ``sim_time_s``,
    ``wall_time_s``, the ``events``, the ``provenance``, the resolved ``scenario`` ...),
    ``failed`` or ``interrupted`` (``error``, ``sim_time_s`` reached, the ``scenario``;
    the time series computed so far is kept). Strict JSON: a non-finite number is
    written as ``null``. Names: docs/results.md.

Every file but the Parquet dataset is written under a temporary name and renamed when
complete (:func:`atomic_path`; the Parquet dataset's parts are, one by one), so a reader
never sees a part of a file.

:func:`read_timeseries` reads any of the three files into arrays, :func:`load_run` a run
directory into a pandas DataFrame with the units and the summary.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

TIMESERIES_PARQUET = "timeseries.parquet"
TIMESERIES_CSV = "timeseries.csv"
TIMESERIES_NPZ = "timeseries.npz"
#: The ``output.timeseries`` choices (module docstring).
FORMATS = ("parquet", "csv", "npz", "none")
#: Default samples per block written (``output.block_rows``): 65,536 rows of 30 columns
#: are 16 MB.
BLOCK_ROWS = 65536
#: Rows of a row group of a Parquet part (a part holds one block): the samples the
#: writer buffers (Parquet and CSV) and the size of its column-major copy.
ROW_GROUP_ROWS = 8192
#: The smallest block worth streaming in (:func:`stream_block_rows`).
MIN_STREAM_ROWS = 1024


def stream_block_rows(block_rows: int) -> int:
    """Rows of the blocks a streamed run hands to its writer and digest: the greatest
    common divisor of ``block_rows`` and a row group (:data:`ROW_GROUP_ROWS`; a row group
    for the default blocks) when it is at least :data:`MIN_STREAM_ROWS`, else
    ``block_rows`` itself. A divisor, so that the blocks of ``block_rows`` (the Parquet
    parts, the head of :class:`~orchestrator.analysis.stream.RunDigest`) are the same;
    the recorder then holds a row group, not a block."""
    rows = math.gcd(int(block_rows), ROW_GROUP_ROWS)
    return rows if rows >= MIN_STREAM_ROWS else int(block_rows)


#: How a Parquet part is encoded: float64 bytes split by significance, then zstd.
PARQUET_OPTIONS: dict[str, Any] = {
    "compression": "zstd",
    "compression_level": 1,
    "use_dictionary": False,
    "use_byte_stream_split": True,
}
COLUMNS_FILE = "columns.json"
SUMMARY_FILE = "summary.json"
STATUSES = ("ok", "ok_with_events", "failed", "interrupted")
#: The statuses of a run that reached its end (``ok_with_events``: with events such as a
#: tether overload, :mod:`orchestrator.runs.events`).
COMPLETED = ("ok", "ok_with_events")


def completed(summary: Mapping[str, Any]) -> bool:
    """Whether the run of ``summary`` reached its end (status ``ok`` or ``ok_with_events``)."""
    return summary.get("status") in COMPLETED


# Unit suffixes of the column names, longest first ("speed_m_s" must not match "_s").
_SUFFIX_UNITS = (
    ("_rad_s", "rad/s"),
    ("_m_s", "m/s"),
    ("_kN", "kN"),
    ("_hz", "Hz"),
    ("_Hz", "Hz"),
    ("_rad", "rad"),
    ("_N", "N"),
    ("_m", "m"),
    ("_s", "s"),
)


def column_unit(name: str) -> str:
    """The unit a column name carries as its suffix (``surge_rate_m_s`` -> ``m/s``), or ``-``."""
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return "-"


def port_units() -> dict[str, str]:
    """The unit of every column a builtin unit records, from its port definitions
    (kite_unit.ports, platform_unit.ports); ``-`` for a dimensionless one."""
    from kite_unit import ports as kite_ports
    from platform_unit import ports as platform_ports

    units = {p.column: p.unit or "-" for p in kite_ports.OUTPUTS if p.column}
    units.update({p.column: p.unit or "-" for p in platform_ports.OUTPUTS if p.column})
    return units


def column_table(
    columns: Sequence[str],
    docs: Mapping[str, str],
    units: Mapping[str, str] | None = None,
) -> dict[str, dict[str, str]]:
    """The content of ``columns.json``: name -> {unit, description}, in column order.

    A column's unit is taken from ``units``, else from the ports of the builtin units
    (:func:`port_units`), else from the name's suffix (:func:`column_unit`).
    """
    units = {**port_units(), **(units or {})}
    return {
        c: {"unit": units.get(c) or column_unit(c), "description": docs.get(c, "")} for c in columns
    }


def float64_array(values: np.ndarray) -> Any:
    """A pyarrow float64 array over the buffer of a contiguous float64 vector (no copy).

    ``pa.array`` checks whether its argument is a pandas object and so imports pandas
    (about 30 MB of resident memory) into a run that never uses it; this does not."""
    import pyarrow as pa

    x = np.ascontiguousarray(values, dtype=np.float64)
    return pa.Array.from_buffers(pa.float64(), x.size, [None, pa.py_buffer(x)])


class TimeSeriesWriter:
    """The writer of a run's time series: opened once, appended block by block, closed once.

    The file (see the module docstring) is created at the first :meth:`append`, together
    with ``columns.json``; samples are buffered up to a row group
    (:data:`ROW_GROUP_ROWS`, at most ``block_rows``) and written a row group at a time
    into the current part (Parquet, by a background thread: module docstring) or the
    file (CSV), so that memory is bounded by a row group or two, not by a block or the
    run.

    Parameters
    ----------
    out_dir : Path
        The run directory.
    columns : sequence of str
        Column names, time first.
    docs : mapping
        Column -> meaning (``columns.json``).
    fmt : {"parquet", "csv", "npz", "none"}
        The file (module docstring).
    units : mapping, optional
        Column -> unit, for columns that are not ports of the builtin units (see
        :func:`column_table`).
    digits : int
        Significant digits of the CSV.
    block_rows : int
        Samples per block written (Parquet: per part file).
    """

    def __init__(
        self,
        out_dir: Path,
        columns: Sequence[str],
        docs: Mapping[str, str],
        *,
        fmt: str = "parquet",
        units: Mapping[str, str] | None = None,
        digits: int = 8,
        block_rows: int = BLOCK_ROWS,
    ):
        if fmt not in FORMATS:
            raise ValueError(f"time-series format must be one of {FORMATS}, got {fmt!r}")
        self.columns = list(columns)
        if len(set(self.columns)) != len(self.columns):
            raise ValueError(f"duplicate time-series columns: {self.columns}")
        if block_rows < 1:
            raise ValueError(f"block_rows must be at least 1, got {block_rows}")
        self.out_dir = Path(out_dir)
        self.fmt = fmt
        self.table = column_table(self.columns, docs, units)
        self.digits = digits
        self.block_rows = int(block_rows)
        #: samples appended so far
        self.rows = 0
        #: the file written (None before the first block and for ``none``)
        self.path: Path | None = None
        self._buffer = np.empty((0, len(self.columns)))
        self._filled = 0
        self._held: list[np.ndarray] = []  # npz and none: the whole run
        self._file: Any = None
        self._parts = 0  # Parquet parts begun before the one being filled
        self._part: Any = None  # the Parquet part being written (its ParquetWriter)
        self._part_rows = 0  # rows handed to it
        # Parquet row groups are encoded and written by one background thread (pyarrow
        # releases the GIL), one row group at a time, while the run goes on
        self._worker: Any = None  # its concurrent.futures.ThreadPoolExecutor
        self._pending: Any = None  # the Future of the row group being written
        self._opened = self._closed = False

    def append(self, block: np.ndarray) -> None:
        """Add samples (rows of ``len(columns)`` values); full blocks are written."""
        block = np.asarray(block, dtype=float).reshape(-1, len(self.columns))
        if not len(block):
            return
        if not self._opened:
            self._open()
        self.rows += len(block)
        if self.fmt in ("npz", "none"):
            self._held.append(block.copy())
            return
        i = 0
        while i < len(block):
            want = self._group_rows()
            if self._filled == 0 and len(block) - i >= want:
                # a whole row group straight from the caller's array
                self._write(block[i : i + want])
                i += want
                continue
            n = min(want - self._filled, len(block) - i)
            self._buffer[self._filled : self._filled + n] = block[i : i + n]
            self._filled += n
            i += n
            if self._filled == want:
                self._write(self._buffer[:want])
                self._filled = 0

    def _group_rows(self) -> int:
        """Rows of the row group being filled: :data:`ROW_GROUP_ROWS`, or fewer where the
        Parquet part (``block_rows``) ends first."""
        return min(ROW_GROUP_ROWS, self.block_rows - self._part_rows)

    def close(self, *, failed: bool = False) -> Path | None:
        """Write what is buffered and close the file; return its path.

        ``failed``: the run stopped early; with ``none`` its samples are kept as npz.
        Nothing is written for a run that recorded no sample.
        """
        if self._closed:
            return self.path
        self._closed = True
        if not self._opened:
            return None
        try:
            if self._filled:
                self._write(self._buffer[: self._filled])
                self._filled = 0
            if self._part_rows:  # the last, shorter part
                self._submit(self._parts, None, end=True)
            self._wait()
        finally:
            if self._worker is not None:
                self._worker.shutdown(wait=True)
                self._worker = None
        if self.fmt in ("npz", "none") and (self.fmt == "npz" or failed):
            data = np.vstack(self._held)
            self.path = self.out_dir / TIMESERIES_NPZ
            with atomic_path(self.path) as tmp:
                np.savez_compressed(
                    tmp, data=data.astype(np.float32), columns=np.array(self.columns)
                )
        self._held = []
        if self._file is not None:  # the CSV: complete, under its own name
            self._file.close()
            self._file = None
            self._rename.close()
        return self.path

    def _open(self) -> None:
        """Create the file (and ``columns.json``): the one place a time series is opened."""
        self._opened = True
        write_text(self.out_dir / COLUMNS_FILE, json.dumps(self.table, indent=2) + "\n")
        if self.fmt in ("parquet", "csv"):
            self._buffer = np.empty((min(self.block_rows, ROW_GROUP_ROWS), len(self.columns)))
        if self.fmt == "csv":
            # appended under a hidden temporary name, renamed by close()
            self.path = self.out_dir / TIMESERIES_CSV
            self._rename = contextlib.ExitStack()
            tmp = self._rename.enter_context(atomic_path(self.path))
            self._file = tmp.open("w", encoding="utf-8", newline="")
            self._file.write(",".join(self.columns) + "\n")
        elif self.fmt == "parquet":
            import pyarrow as pa

            self.path = self.out_dir / TIMESERIES_PARQUET
            if self.path.exists():
                shutil.rmtree(self.path) if self.path.is_dir() else self.path.unlink()
            self.path.mkdir()
            meta = self.table.items()
            self._schema = pa.schema(
                [
                    pa.field(c, pa.float64(), metadata={"unit": u, "description": d})
                    for c, (u, d) in ((c, (m["unit"], m["description"])) for c, m in meta)
                ],
                metadata={"columns": json.dumps(self.table)},
            )

    def _write(self, block: np.ndarray) -> None:
        """Write rows (a row group at most, not beyond the part): the one place a time
        series is appended to."""
        if self.fmt == "csv":
            np.savetxt(self._file, block, delimiter=",", fmt=f"%.{self.digits}g")
            self._file.flush()
            return
        # the column-major copy is a row group's (the caller's array is free again)
        cols = np.ascontiguousarray(block.T, dtype=np.float64)
        self._part_rows += len(block)
        end = self._part_rows == self.block_rows
        self._submit(self._parts, cols, end=end)
        if end:
            self._parts += 1
            self._part_rows = 0

    def _submit(self, index: int, cols: np.ndarray | None, *, end: bool) -> None:
        """Hand a row group (``cols``: one row per column; None: none) of part ``index``
        to the writing thread, after the one before it is written: one row group in
        flight, and an error of the writing (e.g. a full disk) raised here, at the next
        row group, or by :meth:`close`."""
        from concurrent.futures import ThreadPoolExecutor

        self._wait()
        if self._worker is None:
            self._worker = ThreadPoolExecutor(1, thread_name_prefix="awe-cosim-parquet")
        self._pending = self._worker.submit(self._write_group, index, cols, end)

    def _wait(self) -> None:
        """Wait for the row group being written; raise what its writing raised."""
        pending, self._pending = self._pending, None
        if pending is not None:
            pending.result()

    def _write_group(self, index: int, cols: np.ndarray | None, end: bool) -> None:
        """In the writing thread: append a row group to part ``index`` (opened with its
        first row group) and, at ``end``, close the part and give it its name: a part is
        complete or absent."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        name = f"part-{index:06d}.parquet"
        if cols is not None:
            if self._part is None:
                self._part = pq.ParquetWriter(
                    self.path / f".{name}.tmp", self._schema, **PARQUET_OPTIONS
                )
            # each column a view of its row of the copy (float64_array: pa.array would
            # also import pandas to check its argument)
            arrays = [float64_array(x) for x in cols]
            self._part.write_table(pa.Table.from_arrays(arrays, schema=self._schema))
        if end and self._part is not None:
            self._part.close()
            self._part = None
            os.replace(self.path / f".{name}.tmp", self.path / name)


def write_timeseries(
    out_dir: Path,
    data: np.ndarray,
    columns: Sequence[str],
    docs: Mapping[str, str],
    *,
    fmt: str = "parquet",
    units: Mapping[str, str] | None = None,
    digits: int = 8,
) -> Path | None:
    """Write ``data`` (n, len(columns)) and ``columns.json`` at once (a
    :class:`TimeSeriesWriter` given the whole table); return the file written."""
    writer = TimeSeriesWriter(out_dir, columns, docs, fmt=fmt, units=units, digits=digits)
    data = np.asarray(data, dtype=float).reshape(-1, len(writer.columns))
    if not len(data):  # (an empty table still gets its header)
        writer._open()
    writer.append(data)
    return writer.close()


def _damaged(path: Path, exc: BaseException | str) -> Any:
    """A :class:`~orchestrator.errors.RunFolderError` for ``path`` from a reader's error
    (its first line, abbreviated)."""
    from orchestrator.errors import RunFolderError

    if isinstance(exc, RunFolderError):
        return exc
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if len(text) > 160:
        text = text[:157] + "..."
    return RunFolderError(path, text)


#: The errors a damaged file raises in numpy, pandas and pyarrow readers (pyarrow's
#: ArrowException is a subclass of Exception, added where pyarrow is imported).
_READ_ERRORS: tuple[type[BaseException], ...] = (
    OSError,
    ValueError,
    KeyError,
    IndexError,
    TypeError,
    EOFError,
    UnicodeError,
    RecursionError,
)
#: Nesting levels of a JSON file of a run folder read at most.
MAX_JSON_DEPTH = 64


def read_json_file(path: str | Path) -> Any:
    """The JSON value of a file of a run folder.

    Raises
    ------
    RunFolderError
        The file cannot be read, is not UTF-8, not strict JSON, or nested more deeply
        than :data:`MAX_JSON_DEPTH` levels.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeError) as exc:
        raise _damaged(path, f"cannot be read ({exc})") from None

    def _constant(name: str) -> Any:  # NaN, Infinity: not strict JSON
        raise ValueError(f"{name} is not strict JSON")

    try:
        value = json.loads(text, parse_constant=_constant)
    except RecursionError:
        raise _damaged(path, "nested too deeply") from None
    except ValueError as exc:
        raise _damaged(path, f"not valid JSON ({exc})") from None
    if _depth(value) > MAX_JSON_DEPTH:
        raise _damaged(path, f"nested more than {MAX_JSON_DEPTH} levels deep")
    return value


def _depth(value: Any) -> int:
    """The nesting depth of a JSON value (iteratively: no recursion limit)."""
    deepest, todo = 0, [(value, 1)]
    while todo:
        v, d = todo.pop()
        if isinstance(v, dict | list):
            deepest = max(deepest, d)
            todo.extend((x, d + 1) for x in (v.values() if isinstance(v, dict) else v))
    return deepest


def _json_type(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean"}.get(
        type(value), "null" if value is None else "a number"
    )


def read_columns(out_dir: str | Path) -> dict[str, dict[str, str]]:
    """``columns.json`` of a run directory (name -> {unit, description}); empty when the
    folder has none.

    Raises
    ------
    RunFolderError
        The file is damaged or not an object of column -> {"unit": text, ...}.
    """
    path = Path(out_dir) / COLUMNS_FILE
    if not path.is_file():
        return {}
    data = read_json_file(path)
    if not isinstance(data, dict):
        raise _damaged(
            path, f"expected an object of column -> {{unit, description}}, got {_json_type(data)}"
        )
    out: dict[str, dict[str, str]] = {}
    for name, meta in data.items():
        if not isinstance(meta, dict) or not isinstance(meta.get("unit"), str):
            raise _damaged(
                path, f"{name}: expected an object with a text 'unit', got {_json_type(meta)}"
            )
        desc = meta.get("description", "")
        if not isinstance(desc, str):
            raise _damaged(path, f"{name}.description: expected text, got {_json_type(desc)}")
        out[name] = {**meta, "unit": meta["unit"], "description": desc}
    return out


def _check_names(path: Path, names: Sequence[Any]) -> list[str]:
    """The column names of a time-series file: non-empty, unique text."""
    names = list(names)
    if not names:
        raise _damaged(path, "no columns")
    for n in names:
        if not isinstance(n, str) or not n.strip():
            raise _damaged(path, f"column name {n!r} is not a name")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise _damaged(path, f"column {dup[0]!r} appears more than once")
    return names


def _npz_table(path: Path) -> dict[str, np.ndarray]:
    """The arrays ``data`` and ``columns`` of a time-series npz, checked."""
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as z:
            if not hasattr(z, "files") or not {"data", "columns"} <= set(z.files):
                raise _damaged(path, "not a time-series npz (expected arrays data and columns)")
            data, names = z["data"], z["columns"]
    except (*_READ_ERRORS, zipfile.BadZipFile) as exc:
        raise _damaged(path, f"not a readable npz ({exc})") from None
    if names.ndim != 1 or names.dtype.kind != "U":
        raise _damaged(path, "columns: expected a list of names")
    if data.ndim != 2 or data.dtype.kind not in "fiu" or data.shape[1] != len(names):
        raise _damaged(
            path, f"data: expected a table of {len(names)} numeric columns, got shape {data.shape}"
        )
    names = _check_names(path, [str(c) for c in names])
    return {c: data[:, i].astype(float) for i, c in enumerate(names)}


def _csv_frame(path: Path, columns: Sequence[str] | None = None) -> Any:
    """A time-series CSV as a pandas DataFrame of floats (``columns``: only these),
    checked: a header of unique names, numeric rows of as many values."""
    import pandas as pd

    try:
        with path.open(encoding="utf-8", newline="") as f:
            header = f.readline()
    except (OSError, UnicodeError) as exc:
        raise _damaged(path, f"cannot be read ({exc})") from None
    names = _check_names(path, [n.strip() for n in header.strip().split(",")] if header else [])
    try:
        with path.open("rb") as f:
            f.seek(-1, os.SEEK_END)
            complete = f.read(1) == b"\n"
    except OSError as exc:
        raise _damaged(path, f"cannot be read ({exc})") from None
    if not complete:  # every line the writer writes ends with a line break
        raise _damaged(path, "the last line is incomplete (the file is truncated)")
    _missing_columns(path, names, columns)
    import warnings

    try:
        with warnings.catch_warnings():  # a row longer than the header: damaged
            warnings.simplefilter("error", pd.errors.ParserWarning)
            frame = pd.read_csv(
                path,
                usecols=columns,
                dtype=float,
                encoding="utf-8",
                index_col=False,
                on_bad_lines="error",
                keep_default_na=False,  # an empty value (a short row) is damage, not NaN
                na_values=["nan", "-nan"],
            )
    except (
        *_READ_ERRORS,
        pd.errors.ParserError,
        pd.errors.EmptyDataError,
        pd.errors.ParserWarning,
    ) as exc:
        raise _damaged(path, f"not a readable time-series CSV ({exc})") from None
    if list(frame.columns) != [n for n in names if columns is None or n in columns]:
        raise _damaged(path, "the header does not match the rows")
    return frame[list(columns)] if columns is not None else frame


def _missing_columns(path: Path, names: Sequence[str], columns: Sequence[str] | None) -> None:
    from orchestrator.errors import UserError

    missing = [c for c in columns or () if c not in names]
    if missing:
        raise UserError(
            f"{path}: no column {', '.join(missing)} (it has {', '.join(names[:12])}"
            + (", ..." if len(names) > 12 else "")
            + ")"
        )


def read_timeseries(
    path: str | Path, columns: Sequence[str] | None = None
) -> dict[str, np.ndarray]:
    """Read a time-series file (Parquet dataset, CSV or npz) into column name -> array.

    ``columns``: only these (the Parquet file is read column by column).

    Raises
    ------
    RunFolderError
        The file (or a part of the Parquet dataset) is damaged or not a table of
        numeric columns with unique names.
    """
    path = Path(path)
    if path.suffix == ".npz":
        table = _npz_table(path)
        _missing_columns(path, list(table), columns)
        return {c: v for c, v in table.items() if columns is None or c in columns}
    if path.suffix == ".parquet":
        table = _read_parquet(path, columns)
        return {c: _float64_values(table.column(c)) for c in table.column_names}
    frame = _csv_frame(path, columns)
    return {c: frame[c].to_numpy() for c in frame.columns}


def read_rows(path: str | Path, rows: int) -> np.ndarray:
    """The first ``rows`` samples (rows, columns in file order) of a Parquet time series
    written by :class:`TimeSeriesWriter`, read part by part and row group by row group
    (the memory of the rows asked for, not of the file); fewer if it has fewer."""
    import pyarrow.parquet as pq

    path = Path(path)
    parts = sorted(path.glob("part-*.parquet")) if path.is_dir() else [path]
    out: np.ndarray | None = None
    i = 0
    for part in parts:
        if i >= rows:
            break
        f = pq.ParquetFile(part)
        if out is None:
            out = np.empty((rows, len(f.schema_arrow)))
        for g in range(f.num_row_groups):
            table = f.read_row_group(g)
            n = min(table.num_rows, rows - i)
            for j, column in enumerate(table.columns):
                out[i : i + n, j] = _float64_values(column)[:n]
            i += n
            if i >= rows:
                break
    if out is None:
        names = json.loads((path.parent / COLUMNS_FILE).read_text(encoding="utf-8"))
        return np.empty((0, len(names)))
    return out[:i]


def _float64_values(column: Any) -> np.ndarray:
    """The values of a float64 pyarrow column without nulls, from its data buffers
    (``to_numpy`` would import pandas to check its argument)."""
    chunks = [
        np.frombuffer(c.buffers()[1], dtype=np.float64, count=len(c), offset=8 * c.offset)
        if c.null_count == 0
        else c.to_numpy(zero_copy_only=False)
        for c in column.chunks
    ]
    return chunks[0] if len(chunks) == 1 else np.concatenate(chunks)


def _read_parquet(path: Path, columns: Sequence[str] | None = None) -> Any:
    """The Parquet dataset (or file) at ``path`` as one pyarrow Table, parts in order.

    Raises
    ------
    RunFolderError
        A part that is not a readable Parquet file, parts of different columns, a column
        that is not float64.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    errors = (*_READ_ERRORS, pa.ArrowException)
    if path.is_dir():
        parts = sorted(path.glob("part-*.parquet"))
        if not parts:
            names = list(read_columns(path.parent))
            names = [c for c in names if columns is None or c in columns]
            return pa.table({c: pa.array([], pa.float64()) for c in names})
    else:
        parts = [path]
    tables = []
    for p in parts:
        try:
            schema = pq.read_schema(p)
            _check_names(p, schema.names)
            _missing_columns(p, schema.names, columns)
            table = pq.read_table(p, columns=list(columns) if columns is not None else None)
        except errors as exc:
            raise _damaged(p, f"not a readable Parquet file ({exc})") from None
        if tables and table.schema.names != tables[0].schema.names:
            raise _damaged(p, f"has other columns than {parts[0].name}")
        for name, typ in zip(table.schema.names, table.schema.types, strict=True):
            if typ != pa.float64():
                raise _damaged(p, f"column {name!r} is {typ}, expected double (float64)")
        tables.append(table)
    try:
        return pa.concat_tables(tables)
    except errors as exc:
        raise _damaged(path, f"parts that do not fit together ({exc})") from None


def timeseries_file(out_dir: str | Path) -> Path | None:
    """The time-series file of a run directory (Parquet, CSV or npz), or None."""
    for name in (TIMESERIES_PARQUET, TIMESERIES_CSV, TIMESERIES_NPZ):
        path = Path(out_dir) / name
        if path.exists():
            return path
    return None


@dataclass
class RunResults:
    """A run directory loaded by :func:`load_run`.

    Attributes
    ----------
    data : pandas.DataFrame
        The time series, one column per quantity (``data.attrs["units"]``: column ->
        unit).
    columns : dict
        ``columns.json``: column -> {unit, description}.
    summary : dict or None
        ``summary.json`` (None for a run that was killed before it ended).
    path : Path
        The time-series file read.
    """

    data: Any
    columns: dict[str, dict[str, str]]
    summary: dict[str, Any] | None
    path: Path

    @property
    def folder(self) -> Path:
        """The run's output folder (where ``summary.json``, the spectra and figures are)."""
        path = Path(self.path)
        return path if (path / SUMMARY_FILE).is_file() else path.parent

    @property
    def units(self) -> dict[str, str]:
        """Column -> unit."""
        return {c: m["unit"] for c, m in self.columns.items()}

    def to_xarray(self) -> Any:
        """The time series as an :class:`xarray.Dataset` over ``t_s`` (needs xarray), each
        variable with its ``units`` and ``description`` attributes, the summary's status
        as a dataset attribute."""
        ds = self.data.set_index(self.data.columns[0]).to_xarray()
        for c, m in self.columns.items():
            if c in ds.variables:
                ds[c].attrs.update({"units": m["unit"], "description": m["description"]})
        if self.summary is not None:
            ds.attrs["status"] = self.summary.get("status", "")
        return ds


def load_run(out_dir: str | Path, columns: Sequence[str] | None = None) -> RunResults:
    """Load a run directory: its time series as a pandas DataFrame, units and summary.

    ``columns``: read only these (and the time; a Parquet file is read column by
    column). Works on any kind of run and on the partial files of a failed or killed run.
    Columns and summary keys saved under earlier names are read under today's
    (:mod:`orchestrator.analysis.vocabulary`).

    Raises
    ------
    NoTimeSeries
        If the directory has no time-series file (a :class:`FileNotFoundError` too).
    RunFolderError
        If a file of the run (the time series, ``columns.json``, ``summary.json``) is
        damaged: one line naming the file and what is wrong.
    UserError
        If ``columns`` names a column the time series does not have.
    """
    import pandas as pd

    from orchestrator.errors import NoTimeSeries

    out_dir = Path(out_dir)
    path = timeseries_file(out_dir)
    if path is None:
        raise NoTimeSeries(
            out_dir, f"no {TIMESERIES_PARQUET}, {TIMESERIES_CSV} or {TIMESERIES_NPZ}"
        )
    meta = read_columns(out_dir)
    wanted = None
    if columns is not None:
        from orchestrator.analysis.vocabulary import modern_column

        saved = {modern_column(c): c for c in meta}  # today's name -> the file's
        columns = [saved.get(c, c) for c in columns]
        first = next(iter(meta), "t_s")
        wanted = list(dict.fromkeys([first, *columns]))
    if path.suffix == ".parquet":
        frame = _read_parquet(path, wanted).to_pandas()
    elif path.suffix == ".csv":
        frame = _csv_frame(path, wanted)
    else:
        frame = pd.DataFrame(read_timeseries(path, wanted))
    if meta and wanted is None and list(frame.columns) != list(meta):
        raise _damaged(
            out_dir / COLUMNS_FILE,
            f"lists other columns than {path.name} ({len(meta)} and {frame.shape[1]}, "
            f"first {_short(next(iter(meta)))} and {_short(next(iter(frame.columns), None))})",
        )
    if not meta:
        meta = {c: {"unit": column_unit(c), "description": ""} for c in frame.columns}
    meta = {c: m for c, m in meta.items() if c in frame.columns}
    # a run saved under earlier column names reads under today's (analysis.vocabulary)
    from orchestrator.analysis.vocabulary import modern_column

    frame = frame.rename(columns=modern_column)
    meta = {modern_column(c): m for c, m in meta.items()}
    frame.attrs["units"] = {c: m["unit"] for c, m in meta.items()}
    summary_file = out_dir / SUMMARY_FILE
    summary = read_summary(out_dir) if summary_file.is_file() else None
    return RunResults(frame, meta, summary, path)


def _plain(o: Any) -> Any:
    if hasattr(o, "item"):
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON (numpy scalars converted)."""
    write_text(path, json.dumps(data, indent=2, default=_plain) + "\n")


def _finite(o: Any) -> Any:
    """``o`` as plain data with every non-finite float replaced by None (strict JSON)."""
    if isinstance(o, Mapping):
        return {str(k): _finite(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_finite(v) for v in o]
    if isinstance(o, np.ndarray):
        return _finite(o.tolist())
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def run_times(
    started: float, stepping_started: float, stepping_time_s: float, sim_time_s: float
) -> dict[str, float]:
    """The times of a run's summary.

    Parameters
    ----------
    started, stepping_started : float
        :func:`time.perf_counter` [s] when the runner started and when its first step
        began.
    stepping_time_s : float
        Wall time of the stepping [s] (the units' steps, the master's exchanges and the
        streamed writing; not the units' set-up).
    sim_time_s : float
        Simulated time [s].

    Returns
    -------
    dict
        ``setup_time_s`` (building, instantiating and initialising the units, opening
        the files [s]), ``stepping_time_s`` [s], ``wall_time_s`` (the runner's whole time
        up to this call: set-up, stepping, metrics and figures [s]) and
        ``realtime_factor`` = simulated time / stepping time [-].
    """
    return {
        "setup_time_s": max(0.0, stepping_started - started),
        "stepping_time_s": stepping_time_s,
        "wall_time_s": time.perf_counter() - started,
        "realtime_factor": sim_time_s / stepping_time_s if stepping_time_s > 0 else math.inf,
    }


def failed_summary(
    error: BaseException | str,
    *,
    sim_time_s: float | None,
    scenario: Mapping[str, Any] | None = None,
    **extra: Any,
) -> dict[str, Any]:
    """The summary of a run that stopped early: status, error, simulated time reached.

    ``extra`` (e.g. ``name``, ``kind``, ``traceback``) is added before the scenario.
    """
    summary: dict[str, Any] = {"status": "failed", "error": str(error), "sim_time_s": sim_time_s}
    summary.update(extra)
    if scenario is not None:
        summary["scenario"] = dict(scenario)
    return summary


def write_summary(out_dir: Path, summary: Mapping[str, Any]) -> Path:
    """Write ``summary.json`` of a completed, failed or interrupted run; return its path.

    The summary must have a ``status`` of :data:`STATUSES` (a failed or interrupted one
    also ``error`` and ``sim_time_s``). Non-finite numbers become ``null`` so that the
    file is strict JSON (e.g. an infinite real-time factor or an undefined eta).
    """
    status = summary.get("status")
    if status not in STATUSES:
        raise ValueError(f"summary status must be one of {STATUSES}, got {status!r}")
    if status not in COMPLETED and not {"error", "sim_time_s"} <= set(summary):
        raise ValueError(f"a {status} run's summary needs 'error' and 'sim_time_s'")
    path = Path(out_dir) / SUMMARY_FILE
    text = json.dumps(_finite(summary), indent=2, default=_plain, allow_nan=False)
    write_text(path, text + "\n")
    return path


#: Fields of a summary read by the commands that read run folders, with the JSON
#: types they must have when present (``number``: a number or null).
SUMMARY_FIELDS: dict[str, tuple[str, ...]] = {
    "status": ("string",),
    "name": ("string",),
    "kind": ("string",),
    "error": ("string", "null"),
    "scenario": ("object",),
    "spectra": ("object",),
    "provenance": ("object",),
    "events": ("list", "object"),
    "sim_time_s": ("number",),
    "window_start_s": ("number",),
    "window_end_s": ("number",),
    "f_traj_hz": ("number",),
    "span_final_rad": ("number",),
    "statistics_after_s": ("number",),
    "provenance.git_commit": ("string", "null"),
}


def _is(value: Any, kind: str) -> bool:
    if kind == "number":
        return value is None or (isinstance(value, int | float) and not isinstance(value, bool))
    return {
        "string": isinstance(value, str),
        "null": value is None,
        "object": isinstance(value, dict),
        "list": isinstance(value, list),
    }[kind]


def check_summary(path: Path, data: Any) -> dict[str, Any]:
    """``data`` read from the summary file ``path`` if it has the shape of a summary:
    an object with a ``status`` of :data:`STATUSES` and the fields of
    :data:`SUMMARY_FIELDS` of their types; its numbers within float range.

    Raises
    ------
    RunFolderError
        Naming the file, the field and what was expected.
    """
    if not isinstance(data, dict):
        raise _damaged(path, f"expected a JSON object (a run's summary), got {_json_type(data)}")
    for key, kinds in SUMMARY_FIELDS.items():
        section, _, field = key.rpartition(".")
        where = data.get(section) if section else data
        if not isinstance(where, dict) or field not in where:
            continue
        if not any(_is(where[field], k) for k in kinds):
            raise _damaged(
                path,
                f"{key}: expected {' or '.join(kinds)}, got {_json_type(where[field])} "
                f"{_short(where[field])}",
            )
    if "status" not in data:
        raise _damaged(path, "status: missing (expected one of " + ", ".join(STATUSES) + ")")
    if data["status"] not in STATUSES:
        raise _damaged(
            path, f"status: expected one of {', '.join(STATUSES)}, got {_short(data['status'])}"
        )
    todo: list[tuple[str, Any]] = [("", data)]
    while todo:  # a JSON integer beyond the float range is no result of a run
        where, v = todo.pop()
        if isinstance(v, dict):
            todo.extend((f"{where}.{k}" if where else str(k), x) for k, x in v.items())
        elif isinstance(v, list):
            todo.extend((f"{where}[{i}]", x) for i, x in enumerate(v))
        elif isinstance(v, int) and not isinstance(v, bool) and abs(v) > 2**1023:
            raise _damaged(path, f"{where}: {_short(v)} is beyond the range of a float")
    return data


def _short(value: Any) -> str:
    import reprlib

    r = reprlib.Repr()
    r.maxstring = r.maxother = 60
    r.maxlong = 40
    return r.repr(value)


def read_summary(out_dir: str | Path) -> dict[str, Any]:
    """Read ``summary.json`` of a run directory, in today's names (a summary written
    under earlier names is mapped by :func:`orchestrator.analysis.vocabulary.modern_summary`).

    Raises
    ------
    RunFolderError
        If the file cannot be read, is not JSON or not a summary (:func:`check_summary`).
    """
    from orchestrator.analysis.vocabulary import modern_summary

    path = Path(out_dir) / SUMMARY_FILE
    return modern_summary(check_summary(path, read_json_file(path)))


# ---------------------------------------------------------------------- atomic writes
@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary file beside ``path`` to write into; renamed to ``path`` at the end.

    The block writes the temporary file (same directory, same suffix, so writers that
    go by the suffix work); when it ends without an exception the file is flushed to
    disk (fsync), renamed over ``path`` in one step and the directory entry synced. A
    reader therefore sees the old file or the complete new one, never a part; on an
    exception (or an interruption) the temporary file is removed and ``path`` is
    untouched.
    """
    path = Path(path)
    fd, name = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".partial{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        with contextlib.suppress(OSError):  # not every platform can sync a directory
            dir_fd = os.open(path.parent, os.O_RDONLY)
            try:
                os.fsync(dir_fd)
            finally:
                os.close(dir_fd)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")

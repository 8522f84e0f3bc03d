"""Per-cell force traces: a table with a time column and four cell columns (newtons),
optionally a total and the x/y position, whitespace- or comma-separated.

Recognised headers (case-insensitive):
- an earlier robopatient study's ``Time LC_1 LC_2 LC_3 LC_4 Palpation Force X_pos Y_pos``
  (the name "Palpation Force" holds a space; its data columns do not);
- the project's own session and exam samples files (``seq,t_device_s,...,cell1_n..cell4_n,
  total_n,filtered_n,status[,cop_x_mm,cop_y_mm,pain],phase``): time ``t_device_s``, cells
  ``cell<i>_n`` (calibrated and tared, before the moving average), position ``cop_x_mm/cop_y_mm``;
- any other table naming ``time``/``time_s``, four of ``lc_<i>``/``cell<i>``/``cell<i>_n``/``f<i>``,
  optionally ``total``/``total_n``/``palpation force`` and ``x``/``x_pos``/``x_mm`` with ``y`` likewise.
Columns the reader does not use (e.g. ``phase``) are skipped.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robopatient import files
from robopatient.errors import InputError, RobopatientError

TIME_NAMES = ("time", "time_s", "t_device_s", "t_s")
CELL_NAMES = [tuple(f.format(i) for f in ("lc_{}", "lc{}", "cell{}", "cell{}_n", "f{}")) for i in range(1, 5)]
TOTAL_NAMES = ("palpation force", "palpation_force", "total", "total_n", "force")
X_NAMES, Y_NAMES = ("x_pos", "x", "x_mm", "cop_x_mm"), ("y_pos", "y", "y_mm", "cop_y_mm")


class CellTraceError(RobopatientError):
    """A per-cell trace that cannot be replayed; the message names the file and the line."""

    def __init__(self, path: str | Path, message: str):
        self.path = Path(path)
        super().__init__(f"{path}: {message}")


@dataclass
class CellTrace:
    time_s: np.ndarray  # (n,)
    cells_n: np.ndarray  # (n, 4)
    total_n: np.ndarray | None  # (n,) as recorded, if the file has it
    position_mm: np.ndarray | None  # (n, 2) as recorded, if the file has it


def header_columns(line: str) -> list[str]:
    text = line.strip().lower()
    if "," in text:
        return [c.strip() for c in text.split(",")]
    return text.replace("palpation force", "palpation_force").split()


def looks_like_cell_trace(path: str | Path) -> bool:
    try:  # the first line only; a FIFO or device is no trace (files.read_head)
        names = header_columns(files.read_head(path).decode("utf-8", "replace").partition("\n")[0])
    except InputError:
        return False
    return _find(names, TIME_NAMES) is not None and all(_find(names, c) is not None for c in CELL_NAMES)


def _find(names: list[str], options) -> int | None:
    for o in options:
        if o in names:
            return names.index(o)
    return None


def read_cell_trace(path: str | Path) -> CellTrace:
    path = Path(path)
    try:  # through the input gate: a regular file within the size limit (not a FIFO or device)
        header, _, rest = files.read_text(path, "trace").partition("\n")
        body = rest.splitlines()
    except InputError as exc:
        raise CellTraceError(path, f"cannot read: {exc.detail()}") from exc
    names = header_columns(header)
    t_col = _find(names, TIME_NAMES)
    cells = [_find(names, c) for c in CELL_NAMES]
    if t_col is None or None in cells:
        raise CellTraceError(path, f"line 1: expected a time column ({', '.join(TIME_NAMES)}) and four cell "
                                   f"columns (LC_1..LC_4 or cell1_n..cell4_n), got {header.strip()!r}")
    total = _find(names, TOTAL_NAMES)
    x, y = _find(names, X_NAMES), _find(names, Y_NAMES)
    has_pos = x is not None and y is not None
    use = [c for c in [t_col, *cells, total, *((x, y) if has_pos else ())] if c is not None]
    body = [line for line in body if line.strip()]
    if not body:
        raise CellTraceError(path, "no samples")
    try:
        # numpy's C parser over the used columns only (a text `phase` column is skipped).
        data = np.loadtxt(body, delimiter="," if "," in header else None, usecols=use, dtype=np.float64,
                          ndmin=2)
    except ValueError as exc:
        raise CellTraceError(path, f"samples do not parse: {exc}") from exc
    if not np.isfinite(data[:, :5]).all():
        bad = int(np.flatnonzero(~np.isfinite(data[:, :5]).all(axis=1))[0]) + 2
        raise CellTraceError(path, f"line {bad}: time and cell values must be finite numbers")
    if np.any(np.diff(data[:, 0]) < 0):
        bad = int(np.flatnonzero(np.diff(data[:, 0]) < 0)[0]) + 3
        raise CellTraceError(path, f"line {bad}: time goes backwards")
    k = 5
    tot = data[:, k].copy() if total is not None else None
    k += total is not None
    pos = data[:, k:k + 2].copy() if has_pos else None
    return CellTrace(data[:, 0].copy(), data[:, 1:5].copy(), tot, pos)


def write_cell_trace(path: str | Path, trace: CellTrace) -> None:
    """The earlier study's layout: ``Time LC_1 LC_2 LC_3 LC_4 Palpation Force X_pos Y_pos``."""
    total = trace.total_n if trace.total_n is not None else trace.cells_n.sum(axis=1)
    pos = trace.position_mm if trace.position_mm is not None else np.full((len(total), 2), np.nan)
    rows = np.column_stack([trace.time_s, trace.cells_n, total, pos])
    lines = ["Time LC_1 LC_2 LC_3 LC_4 Palpation Force X_pos Y_pos"]
    lines += [" ".join(f"{v:.4f}" for v in r) for r in rows]
    Path(path).write_text("\n".join(lines) + "\n", encoding="ascii")

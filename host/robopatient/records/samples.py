"""Sample files (force samples as CSV, one line per frame) and the CSV text of record values.

A study attempt's samples file has SAMPLE_COLUMNS; a teaching exam's adds numeric columns
before `phase`, which stays last. `read_samples` reads both.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from robopatient import files
from robopatient.errors import InputError
from robopatient.records.errors import RecordError, gated

SAMPLE_COLUMNS = ("seq", "t_device_s", "t_host_s", "cell1_n", "cell2_n", "cell3_n", "cell4_n",
                  "total_n", "filtered_n", "status", "phase")


def format_value(v: Any) -> str:
    """CSV text of a value: '' for None/NaN, 1/0 for bools, shortest exact repr for floats."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, (float, np.floating)):
        return "" if not np.isfinite(v) else repr(float(v))
    return str(v)


def csv_line(values: list[Any]) -> bytes:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([format_value(v) for v in values])
    return buf.getvalue().encode("utf-8")


def samples_csv(seq: np.ndarray, t_device: np.ndarray, t_host: np.ndarray, cells: np.ndarray,
                total: np.ndarray, filtered: np.ndarray, status: np.ndarray, phase: list[str],
                extra: dict[str, np.ndarray] | None = None, header: bool = True) -> bytes:
    """The samples file of one attempt. Formatted by hand over Python lists (np.savetxt cannot
    mix in the text phase column and is slower than this). `extra` numeric columns (4 decimals,
    `nan` where absent) go before `phase`, which stays last."""
    packed = (status.astype(np.int64) << (np.arange(status.shape[1]) * 4)).sum(axis=1)
    extra = extra or {}
    cols = [np.asarray(seq).tolist(), t_device.tolist(), t_host.tolist(), *cells.T.tolist(), total.tolist(),
            filtered.tolist(), packed.tolist()]
    cols += [np.asarray(x, dtype=float).tolist() for x in extra.values()]
    cols.append(phase)
    fmt = ("{},{:.6f},{:.6f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{}" + ",{:.4f}" * len(extra) + ",{}").format
    names = [*SAMPLE_COLUMNS[:-1], *extra, SAMPLE_COLUMNS[-1]]
    lines = ([",".join(names)] if header else []) + [fmt(*r) for r in zip(*cols)]
    return ("\n".join(lines) + "\n").encode("ascii") if lines else b""


def read_samples(path: Path) -> dict[str, np.ndarray]:
    """A samples file as arrays (numbers as float64; phase as str)."""
    try:  # a regular file, never through a link, within the size limit
        lines = files.read_text(path, "samples", no_follow=True, encoding="ascii").splitlines()
    except InputError as exc:
        raise gated(exc) from exc
    names = tuple(lines[0].split(",")) if lines else ()
    # The study's columns, optionally more numeric ones before `phase` (teaching exams).
    if names[:len(SAMPLE_COLUMNS) - 1] != SAMPLE_COLUMNS[:-1] or names[-1:] != SAMPLE_COLUMNS[-1:]:
        raise RecordError(path, f"line 1: expected columns {','.join(SAMPLE_COLUMNS)}")
    body = lines[1:]
    numeric = names[:-1]
    if not body:
        return {**{name: np.empty(0) for name in numeric}, "phase": np.empty(0, dtype=str)}
    try:
        # numpy's C parser: ~10x faster than the csv module on 3000-line files.
        numbers = np.loadtxt(body, delimiter=",", usecols=range(len(numeric)), dtype=np.float64,
                             ndmin=2).reshape(len(body), len(numeric))
        phase = np.array([line.rsplit(",", 1)[1] for line in body], dtype=str)
    except (ValueError, IndexError) as exc:
        raise RecordError(path, f"samples do not parse: {exc}") from exc
    out = {name: numbers[:, i] for i, name in enumerate(numeric)}
    out["phase"] = phase
    return out

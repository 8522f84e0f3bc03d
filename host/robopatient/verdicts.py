"""Benchmarks judge themselves: each target is a measured key, a comparison and a bound, with where the
bound comes from; `judge` turns measurements into PASS / FAIL (SKIP when the value was not measured,
e.g. a part switched off), `report` prints them and gives the exit status (`--check`: a FAIL exits 1).

Every `robopatient bench ...` puts the verdicts in its --json object under "verdicts" and the overall
result under "pass"."""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

_OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq}


@dataclass(frozen=True)
class Target:
    key: str  # the measured value's name (in the bench's result, or a name given by the bench)
    op: str  # one of < <= > >= ==
    bound: float
    unit: str = ""
    why: str = ""  # where the bound comes from (a source, or "judgement call: ...")


def judge(values: Mapping[str, Any], targets: Sequence[Target]) -> list[dict[str, Any]]:
    """One verdict per target: {key, value, op, bound, unit, why, verdict: PASS | FAIL | SKIP}."""
    out = []
    for t in targets:
        value = values.get(t.key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
            verdict = "SKIP"
        else:
            verdict = "PASS" if _OPS[t.op](value, t.bound) else "FAIL"
        out.append({"key": t.key, "value": value, "op": t.op, "bound": t.bound, "unit": t.unit, "why": t.why,
                    "verdict": verdict})
    return out


def passed(verdicts: Sequence[Mapping[str, Any]]) -> bool:
    return all(v["verdict"] != "FAIL" for v in verdicts)


def _number(x: float) -> str:
    return f"{x:,.0f}" if abs(x) >= 10_000 else f"{x:.4g}"


def lines(verdicts: Sequence[Mapping[str, Any]]) -> list[str]:
    """`PASS  key  value  (target op bound unit)` per verdict, then the overall line."""
    out = []
    for v in verdicts:
        value = "not measured" if v["verdict"] == "SKIP" else _number(v["value"])
        unit = f" {v['unit']}" if v["unit"] else ""
        out.append(f"{v['verdict']:<4}  {v['key']:<40} {value}{unit if v['verdict'] != 'SKIP' else ''}  "
                   f"(target {v['op']} {_number(v['bound'])}{unit})")
    failed = sum(v["verdict"] == "FAIL" for v in verdicts)
    out.append(f"{'FAIL' if failed else 'PASS'}: {len(verdicts) - failed} of {len(verdicts)} targets met"
               if verdicts else "no targets to judge")
    return out


def attach(result: dict[str, Any], verdicts: list[dict[str, Any]]) -> None:
    """The verdicts into a bench's JSON result."""
    result["verdicts"] = verdicts
    result["pass"] = passed(verdicts)


def exit_status(verdicts: Sequence[Mapping[str, Any]], args: Any) -> int:
    """0, or 1 when a target was missed and the command was given --check (`args.check`)."""
    return 1 if getattr(args, "check", False) and not passed(verdicts) else 0

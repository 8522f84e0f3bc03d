"""What the trainee found out of the patient's signs: each manoeuvre's record, summed up per sign.

The pain model records every test of a sign (pain.py: a breath in with the hand held, a cough,
a tap, a light touch on a guarded site, a press on Rovsing's site, a fast release); the exam
keeps them with their exam time. A sign of the case is *elicited* when the trainee tested it
where it is sought (its site; for a cough anywhere), and *positive* when the patient showed it.
A test done elsewhere (Murphy's manoeuvre on the left) is kept as a manoeuvre with no site: it
elicits nothing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robopatient.teaching.cases import Case


def sign_summary(case: Case, records: list[dict[str, Any]]) -> dict[str, dict[str, bool]]:
    """{sign: {elicited, positive}} for every sign the case models."""
    out = {}
    for sign in case.signs:
        mine = [r for r in records if r["sign"] == sign and r["site"] is not None]
        out[sign] = {"elicited": bool(mine), "positive": any(r["positive"] for r in mine)}
    return out


def manoeuvres(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The tests the trainee did that the debrief lists (not every tested frame of a press)."""
    return [{k: r[k] for k in ("t_s", "sign", "site", "positive", "region", "force_n")} for r in records
            if r["sign"] in ("murphy", "cough", "percussion") or r["positive"]]


def first_touch_s(t_s: np.ndarray, force_n: np.ndarray, touch_min_n: float) -> float | None:
    """Exam time of the first frame at or above touch_min_n (None: never touched)."""
    hit = np.flatnonzero(np.asarray(force_n) >= touch_min_n)
    return float(t_s[hit[0]]) if len(hit) else None


def asked_first(asks_s: list[float], t_s: np.ndarray, force_n: np.ndarray, touch_min_n: float) -> bool:
    """The trainee asked where it hurts before touching the abdomen."""
    touch = first_touch_s(t_s, force_n, touch_min_n)
    return bool(asks_s) and (touch is None or min(asks_s) <= touch)

"""The exam's states and transitions, as a table (robopatient.transitions); no I/O.

READY (tare, then waiting for `begin()` or the first press) -> EXAMINING (the trainee
palpates) -> ANSWERING (`done()`: where does it hurt?) -> DEBRIEF (`answer(region)`, None = "no
tenderness"); `abort()` -> ABORTED from any of the first three. A source that ends (replay) or an
exam longer than `teaching.max_duration_s` goes to DEBRIEF with no answer given. A write that
fails (disk full, drive gone) ends the exam in ABORTED, also after its debrief was computed.
What each event does besides (the debrief, the marks on the folder) is the engine's.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

from robopatient.transitions import Table


class ExamState(enum.Enum):
    READY = "ready"
    EXAMINING = "examining"
    ANSWERING = "answering"
    DEBRIEF = "debrief"
    ABORTED = "aborted"


class ExamInput(enum.Enum):
    BEGIN = "begin"  # begin() or the first press
    DONE = "done"  # the trainee has finished palpating
    ANSWER = "answer"  # where it hurts (a region, or None: no tenderness)
    ABORT = "abort"
    SOURCE_ENDED = "source_ended"  # a replay reached its end
    TIMEOUT = "timeout"  # longer than teaching.max_duration_s
    FAIL = "fail"  # a write failed
    INSPIRE = "inspire"  # the patient is asked to breathe in (Murphy's sign)
    COUGH = "cough"  # ... to cough (cough tenderness)
    ASK = "ask"  # ... where it hurts (before touching, as taught: it begins the exam)


TERMINAL = (ExamState.DEBRIEF, ExamState.ABORTED)

_S, _I = ExamState, ExamInput
TABLE = Table([
    (_S.READY, _I.BEGIN, _S.EXAMINING),
    (_S.READY, _I.ABORT, _S.ABORTED),
    (_S.READY, _I.FAIL, _S.ABORTED),
    (_S.READY, _I.ASK, _S.EXAMINING),
    (_S.EXAMINING, _I.ASK, _S.EXAMINING),
    (_S.EXAMINING, _I.INSPIRE, _S.EXAMINING),
    (_S.EXAMINING, _I.COUGH, _S.EXAMINING),
    (_S.EXAMINING, _I.DONE, _S.ANSWERING),
    (_S.EXAMINING, _I.ABORT, _S.ABORTED),
    (_S.EXAMINING, _I.SOURCE_ENDED, _S.DEBRIEF),
    (_S.EXAMINING, _I.TIMEOUT, _S.DEBRIEF),
    (_S.EXAMINING, _I.FAIL, _S.ABORTED),
    (_S.ANSWERING, _I.ANSWER, _S.DEBRIEF),
    (_S.ANSWERING, _I.ABORT, _S.ABORTED),
    (_S.ANSWERING, _I.SOURCE_ENDED, _S.DEBRIEF),
    (_S.ANSWERING, _I.FAIL, _S.ABORTED),
    (_S.DEBRIEF, _I.FAIL, _S.ABORTED),  # the last flush after the debrief
], initial=_S.READY, final=TERMINAL)


@dataclass
class Input:
    kind: ExamInput
    value: Any = None

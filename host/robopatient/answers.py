"""A trial's answer: one enum for the whole program (the reference study's files spell it apart).

The trainee's tablet sends Agree or Disagree; no key within the decision window is `NONE`
(reward 0.5 by default). Session logs, events, the UI, learning and analysis all use these
values ("agree", "disagree", "none"); only `reference_format` maps them to the study's Choice
column (`1`, `0`, `n`). A leaf module: every layer may import it.
"""

from __future__ import annotations

import enum

from robopatient.errors import RobopatientError


class Answer(enum.StrEnum):
    AGREE = "agree"
    DISAGREE = "disagree"
    NONE = "none"  # no answer in the decision window

    @classmethod
    def parse(cls, text: str) -> Answer:
        """The answer spelled `text` in a session log; ValueError for anything else.

        Session logs written before this enum left the field empty for no answer.
        """
        if text == "":
            return cls.NONE
        try:
            return cls(text)
        except ValueError:
            raise RobopatientError(f"answer {text!r} is not one of agree, disagree, none") from None

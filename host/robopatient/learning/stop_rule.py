"""The study's stop rule: at least `min_agree` Agree answers in the last `window` trials.

No answer counts as not-Agree. Record only trials in which the sound played (those are the
trials the participant judged). Once met it stays met; `met_at` is the 1-based count of
recorded trials at which it was first met.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from robopatient.answers import Answer
from robopatient.config import ConfigError, LearningConfig


class StopRule:
    def __init__(self, window: int = 10, min_agree: int = 8):
        if window < 1 or not 1 <= min_agree <= window:
            raise ConfigError(f"stop rule needs window >= 1 and 1 <= min_agree <= window, "
                              f"got window={window}, min_agree={min_agree}")
        self.window = window
        self.min_agree = min_agree
        self._recent: deque[bool] = deque(maxlen=window)
        self.count = 0
        self.met_at: int | None = None

    @classmethod
    def from_config(cls, config: LearningConfig) -> "StopRule":
        return cls(config.stop_window, config.stop_min_agree)

    @property
    def met(self) -> bool:
        return self.met_at is not None

    @property
    def agrees_in_window(self) -> int:
        return sum(self._recent)

    def record(self, answer: Answer) -> bool:
        """Add one trial's answer; True if the rule is (now or already) met."""
        if answer not in (Answer.AGREE, Answer.DISAGREE, Answer.NONE):
            raise ValueError(f"answer must be an Answer (agree, disagree, none), got {answer!r}")
        self._recent.append(answer == Answer.AGREE)
        self.count += 1
        if self.met_at is None and self.agrees_in_window >= self.min_agree:
            self.met_at = self.count
        return self.met

    def state_dict(self) -> dict[str, Any]:
        return {"window": self.window, "min_agree": self.min_agree, "recent": list(self._recent),
                "count": self.count, "met_at": self.met_at}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        fresh = StopRule(state["window"], state["min_agree"])  # validates the numbers
        self.window, self.min_agree = fresh.window, fresh.min_agree
        self._recent = deque((bool(v) for v in state["recent"]), maxlen=self.window)
        self.count = int(state["count"])
        self.met_at = state["met_at"]

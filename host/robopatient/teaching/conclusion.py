"""The trainee's conclusion, as an examiner asks for it, and how it is judged against the case.

Forms (press files' `answer = ...`, the answer screen, `ExamEngine.answer`):
    "none"                     no tenderness
    "right_iliac"              one tender region (old press files: still the same meaning)
    ["right_iliac", ...]       several tender regions
    "generalised"              generalised tenderness (peritonism everywhere)
with optional signs the trainee elicited (`signs = ["rebound", "rovsing"]`).

Judged on where it is tender: a normal abdomen is answered "none"; a case tender everywhere
"generalised" (naming all nine regions is the same; naming one is wrong); a focal case by its
tender regions, exactly. Signs are judged apart (debrief item `signs`): a sign named must have
been found in this exam.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from robopatient.errors import RobopatientError
from robopatient.teaching.abdomen import REGION_TITLES, REGIONS

KINDS = ("none", "regions", "generalised")
# Signs a trainee may name; which of them a case can show is the case's (and the exam's) business.
SIGNS: dict[str, str] = {"rebound": "rebound tenderness", "rovsing": "Rovsing's sign", "murphy": "Murphy's sign",
                         "cough": "cough tenderness", "percussion": "percussion tenderness", "guarding": "guarding"}
GENERALISED = "generalised"


class ConclusionError(RobopatientError):
    """A conclusion that cannot be understood; the message says what is allowed."""


@dataclass(frozen=True)
class Conclusion:
    kind: str  # none, regions, generalised
    regions: tuple[str, ...] = ()  # in map order
    signs: tuple[str, ...] = ()

    @staticmethod
    def parse(answer: Any, signs: Any = ()) -> "Conclusion":
        """From the press-file / JSON forms; a Conclusion passes through (signs then ignored)."""
        if isinstance(answer, Conclusion):
            return answer
        if signs is None:
            signs = ()
        if isinstance(signs, str) or not all(isinstance(s, str) for s in signs):
            raise ConclusionError(f"signs: expected a list of sign names ({', '.join(SIGNS)}), got {signs!r}")
        bad = [s for s in signs if s not in SIGNS]
        if bad:
            raise ConclusionError(f"signs: {', '.join(map(repr, bad))} not known; signs: {', '.join(SIGNS)}")
        named = tuple(s for s in SIGNS if s in signs)
        if answer is None or answer == "none":
            return Conclusion("none", (), named)
        if answer in (GENERALISED, "generalized"):
            return Conclusion("generalised", (), named)
        regions = [answer] if isinstance(answer, str) else answer
        if not isinstance(regions, (list, tuple)) or not regions or not all(isinstance(r, str) for r in regions):
            raise ConclusionError(f"answer: {answer!r} is not allowed; expected 'none', 'generalised', a region "
                                  f"or a list of regions ({', '.join(REGIONS)})")
        bad = [r for r in regions if r not in REGIONS]
        if bad:
            raise ConclusionError(f"answer: {', '.join(map(repr, bad))} not a region; regions: {', '.join(REGIONS)}")
        if len(set(regions)) == len(REGIONS):
            return Conclusion("generalised", (), named)
        return Conclusion("regions", tuple(r for r in REGIONS if r in regions), named)

    @property
    def first_region(self) -> str | None:
        return self.regions[0] if self.regions else None

    def text(self) -> str:
        if self.kind == "none":
            what = "no tenderness"
        elif self.kind == "generalised":
            what = "generalised tenderness"
        else:
            what = "tender " + ", ".join(REGION_TITLES[r] for r in self.regions)
        return what + ("; " + ", ".join(SIGNS[s] for s in self.signs) if self.signs else "")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "regions": list(self.regions), "signs": list(self.signs)}


def truth(tender_regions: tuple[str, ...] | list[str]) -> Conclusion:
    """The right conclusion for a case with these tender regions."""
    if not tender_regions:
        return Conclusion("none")
    if len(set(tender_regions)) == len(REGIONS):
        return Conclusion("generalised")
    return Conclusion("regions", tuple(r for r in REGIONS if r in tender_regions))


def judge(said: Conclusion | None, tender_regions: tuple[str, ...] | list[str]) -> dict[str, Any]:
    """Right or wrong, and what was right and wrong (missed and wrongly named regions)."""
    right = truth(tender_regions)
    if said is None:
        return {"correct": False, "expected": right.to_dict(), "missed": list(right.regions), "wrong": [],
                "detail": "no conclusion given; the right one: " + right.text()}
    correct = said.kind == right.kind and said.regions == right.regions
    missed = [r for r in right.regions if r not in said.regions] if right.kind == "regions" else []
    wrong = [r for r in said.regions if r not in right.regions] if said.kind == "regions" else []
    if correct:
        detail = "right: " + right.text()
    elif right.kind == "generalised" and said.kind == "regions":
        detail = "tender everywhere: answer generalised tenderness, not one region"
    else:
        parts = [f"you said {said.text().split(';')[0]}; the right answer: {right.text()}"]
        if missed:
            parts.append("missed " + ", ".join(REGION_TITLES[r] for r in missed))
        if wrong:
            parts.append("not tender: " + ", ".join(REGION_TITLES[r] for r in wrong))
        detail = "; ".join(parts)
    return {"correct": correct, "expected": right.to_dict(), "missed": missed, "wrong": wrong, "detail": detail}

"""Pure statistical functions. Every test returns a TestResult that names the test and its
assumptions, so the report can state them next to the number.

The tests themselves are scipy.stats; this module only shapes inputs, guards degenerate data
(an empty group, all-equal values) with a reason instead of an exception, and words the
assumptions.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import stats

from robopatient.analysis.loading import AGREE, DISAGREE, NO_ANSWER
from robopatient.analysis.measures import cumulative_agree  # noqa: F401  (part of this API)

FISHER = "Fisher exact test (two-sided)"
CHI2_UNIFORM = "Chi-square goodness-of-fit test against a uniform distribution"
CHI2_INDEPENDENCE = "Chi-square test of independence"
KRUSKAL = "Kruskal-Wallis H test"
MANN_WHITNEY = "Mann-Whitney U test (two-sided)"
WELCH = "Welch's t-test (two-sided, unequal variances)"
WILCOXON = "Wilcoxon signed-rank test (two-sided, exact)"

ASSUMPTIONS = {
    FISHER: "Independent trials; row and column totals treated as fixed (conditional test); "
            "exact, so valid for small counts. Trials of one participant are not truly "
            "independent, so a pooled table overstates the evidence.",
    CHI2_UNIFORM: "Independent observations; each category's expected count at least 5 "
                  "(the chi-square approximation); the null is that every level is equally likely.",
    CHI2_INDEPENDENCE: "Independent observations; expected count at least 5 in (nearly) every "
                       "cell; pooled over participants, so individual differences are ignored.",
    KRUSKAL: "Independent observations in each group; ordinal data; it tests whether one group "
             "tends to give larger values (a shift of similarly shaped distributions). Trials "
             "are repeated measures within participants, so pooled p-values are optimistic.",
    MANN_WHITNEY: "Two independent samples of ordinal data; it tests whether values of one "
                  "sample tend to be larger (stochastic dominance). Pooled trials are repeated "
                  "measures within participants, so the p-value is optimistic.",
    WELCH: "Two independent samples; their means approximately normal (large samples by the "
           "central limit theorem); variances may differ. Pooled trials are repeated measures "
           "within participants, so the p-value is optimistic.",
    WILCOXON: "Paired differences (one pair per participant) independent and symmetric about "
              "their median. With n pairs the smallest possible two-sided p is 2/2^n "
              "(0.0625 for 5 participants), so few participants can never reach p < 0.05.",
}


@dataclass(frozen=True)
class TestResult:
    __test__ = False  # not a pytest test class

    test: str  # one of the names above
    question: str
    statistic_name: str
    statistic: float
    p_value: float  # nan when the test could not be run (see detail)
    n: int
    detail: str = ""

    @property
    def assumptions(self) -> str:
        return ASSUMPTIONS[self.test]


# --------------------------------------------------------------------------- descriptive


@dataclass(frozen=True)
class Rates:
    n: int
    agree: int
    disagree: int
    no_answer: int

    @property
    def answered(self) -> int:
        return self.agree + self.disagree

    @property
    def agree_rate(self) -> float:
        return self.agree / self.n if self.n else math.nan

    @property
    def disagree_rate(self) -> float:
        return self.disagree / self.n if self.n else math.nan

    @property
    def no_answer_rate(self) -> float:
        return self.no_answer / self.n if self.n else math.nan

    @property
    def agree_rate_answered(self) -> float:
        """No answer is its own category: it is left out here, never counted as Disagree."""
        return self.agree / self.answered if self.answered else math.nan


def rates(choices: Sequence[str]) -> Rates:
    c = Counter(choices)
    unknown = set(c) - {AGREE, DISAGREE, NO_ANSWER}
    if unknown:
        raise ValueError(f"unknown choice(s) {sorted(unknown)}")
    return Rates(len(choices), c[AGREE], c[DISAGREE], c[NO_ANSWER])


def describe(values: Sequence[float] | np.ndarray) -> dict[str, float]:
    """n, mean, sd (ddof 1), median, quartiles, min, max of the finite values."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"n": 0, **{k: math.nan for k in ("mean", "sd", "median", "q1", "q3", "min", "max")}}
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"n": int(v.size), "mean": float(v.mean()),
            "sd": float(v.std(ddof=1)) if v.size > 1 else math.nan,
            "median": float(med), "q1": float(q1), "q3": float(q3),
            "min": float(v.min()), "max": float(v.max())}


def modes(values: Sequence[float]) -> tuple[tuple[float, ...], int]:
    """All most frequent values (ties kept, ascending) and their count; ((), 0) when empty."""
    c = Counter(values)
    if not c:
        return (), 0
    top = max(c.values())
    return tuple(sorted(v for v, k in c.items() if k == top)), top


def level_index(value: float, levels: Sequence[float], rel_tol: float = 1e-3) -> int | None:
    """Index of the level `value` matches (tables round to 5 digits, hence the tolerance)."""
    return next((i for i, level in enumerate(levels)
                 if math.isclose(value, level, rel_tol=rel_tol)), None)


def level_counts(values: Sequence[float], levels: Sequence[float]) -> tuple[list[int], int]:
    """Counts per level and the number of values that match no level."""
    counts = [0] * len(levels)
    other = 0
    for v in values:
        i = level_index(v, levels)
        if i is None:
            other += 1
        else:
            counts[i] += 1
    return counts, other


def first_last_table(choices: Sequence[str], window: int) -> tuple[np.ndarray, int]:
    """[[agree, disagree] of the first `window` trials, [...] of the last]; no-answers are left
    out. The window shrinks to half the trials when there are fewer than 2 x window."""
    w = min(window, len(choices) // 2)
    table = np.array([[sum(c == AGREE for c in part), sum(c == DISAGREE for c in part)]
                      for part in (choices[:w], choices[len(choices) - w:])])
    return table, w


# --------------------------------------------------------------------------- tests


def _not_run(test: str, question: str, statistic_name: str, n: int, why: str) -> TestResult:
    return TestResult(test, question, statistic_name, math.nan, math.nan, n, f"not run: {why}")


def fisher_2x2(counts: npt.ArrayLike, question: str, detail: str = "") -> TestResult:
    table = np.asarray(counts, dtype=int)
    n = int(table.sum())
    if (table.sum(axis=1) == 0).any() or (table.sum(axis=0) == 0).any():
        return _not_run(FISHER, question, "odds ratio", n, "a row or column of the table is empty")
    res = stats.fisher_exact(table, alternative="two-sided")
    return TestResult(FISHER, question, "odds ratio", float(res.statistic), float(res.pvalue), n,
                      detail)


def chi_square_uniform(counts: npt.ArrayLike, question: str) -> TestResult:
    c = np.asarray(counts, dtype=float)
    n = int(c.sum())
    if n == 0 or c.size < 2:
        return _not_run(CHI2_UNIFORM, question, "chi2", n, "no data")
    res = stats.chisquare(c)
    expected = n / c.size
    detail = f"df {c.size - 1}, expected {expected:.1f} per level"
    if expected < 5:
        detail += " (< 5: the approximation is doubtful)"
    return TestResult(CHI2_UNIFORM, question, "chi2", float(res.statistic), float(res.pvalue), n,
                      detail)


def chi_square_independence(counts: npt.ArrayLike, question: str) -> TestResult:
    table = np.asarray(counts, dtype=float)
    # Empty rows/columns carry no information and make expected counts zero (scipy refuses).
    table = table[table.sum(axis=1) > 0][:, table.sum(axis=0) > 0]
    n = int(table.sum())
    if table.ndim != 2 or min(table.shape) < 2:
        return _not_run(CHI2_INDEPENDENCE, question, "chi2", n, "fewer than two non-empty rows "
                                                                "or columns")
    res = stats.chi2_contingency(table, correction=False)
    detail = f"df {res.dof}, smallest expected count {res.expected_freq.min():.1f}"
    if res.expected_freq.min() < 5:
        detail += " (< 5: the approximation is doubtful)"
    return TestResult(CHI2_INDEPENDENCE, question, "chi2", float(res.statistic),
                      float(res.pvalue), n, detail)


def _finite(values: npt.ArrayLike) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    return v[np.isfinite(v)]


def kruskal(groups: Sequence[npt.ArrayLike], question: str) -> TestResult:
    samples = [g for g in (_finite(g) for g in groups) if g.size]
    n = sum(g.size for g in samples)
    if len(samples) < 2:
        return _not_run(KRUSKAL, question, "H", n, "fewer than two non-empty groups")
    if np.unique(np.concatenate(samples)).size < 2:
        return _not_run(KRUSKAL, question, "H", n, "all values are equal")
    res = stats.kruskal(*samples)
    return TestResult(KRUSKAL, question, "H", float(res.statistic), float(res.pvalue), n,
                      f"{len(samples)} groups")


def mann_whitney(first: npt.ArrayLike, second: npt.ArrayLike, question: str) -> TestResult:
    a, b = _finite(first), _finite(second)
    n = a.size + b.size
    if not a.size or not b.size:
        return _not_run(MANN_WHITNEY, question, "U", n, "an empty sample")
    res = stats.mannwhitneyu(a, b, alternative="two-sided")
    return TestResult(MANN_WHITNEY, question, "U", float(res.statistic), float(res.pvalue), n,
                      f"medians {np.median(a):.3g} vs {np.median(b):.3g} (n {a.size} vs {b.size})")


def welch_t(first: npt.ArrayLike, second: npt.ArrayLike, question: str) -> TestResult:
    a, b = _finite(first), _finite(second)
    n = a.size + b.size
    if a.size < 2 or b.size < 2:
        return _not_run(WELCH, question, "t", n, "fewer than two values in a sample")
    res = stats.ttest_ind(a, b, equal_var=False)
    return TestResult(WELCH, question, "t", float(res.statistic), float(res.pvalue), n,
                      f"means {a.mean():.3g} vs {b.mean():.3g} (n {a.size} vs {b.size})")


def wilcoxon_paired(first: npt.ArrayLike, second: npt.ArrayLike, question: str) -> TestResult:
    a, b = np.asarray(first, dtype=float), np.asarray(second, dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    if a.size < 2 or np.all(a == b):
        return _not_run(WILCOXON, question, "W", int(a.size), "fewer than two non-zero differences")
    res = stats.wilcoxon(a, b, alternative="two-sided", method="exact")
    return TestResult(WILCOXON, question, "W", float(res.statistic), float(res.pvalue),
                      int(a.size), f"{a.size} pairs, median difference {np.median(a - b):.3g}")


def benjamini_hochberg(p_values: Sequence[float]) -> list[float]:
    """BH-adjusted p-values (q); nan stays nan. Many tests in one report: some p < 0.05 by
    chance alone, so the report shows q next to p."""
    p = np.asarray(p_values, dtype=float)
    q = np.full(p.shape, np.nan)
    ok = np.isfinite(p)
    if ok.any():
        q[ok] = stats.false_discovery_control(p[ok], method="bh")
    return q.tolist()

import math

import numpy as np
import pytest

from robopatient.analysis import stats
from robopatient.analysis.loading import AGREE as A
from robopatient.analysis.loading import DISAGREE as D
from robopatient.analysis.loading import NO_ANSWER as N
from robopatient.analysis.measures import measure_trace
from robopatient.reference_format import Trace


def test_rates_keep_no_answer_apart():
    r = stats.rates([A, A, D, N, N, A])
    assert (r.n, r.agree, r.disagree, r.no_answer) == (6, 3, 1, 2)
    assert r.disagree_rate == pytest.approx(1 / 6)  # not 3/6: no answer is not a Disagree
    assert r.no_answer_rate == pytest.approx(2 / 6)
    assert r.agree_rate_answered == pytest.approx(3 / 4)
    assert math.isnan(stats.rates([N, N]).agree_rate_answered)
    with pytest.raises(ValueError, match="unknown choice"):
        stats.rates(["1"])


def test_cumulative_agree_counts_answered_trials_only():
    c = stats.cumulative_agree([N, A, D, N, A])
    assert math.isnan(c[0])
    assert c[1:].tolist() == [1.0, 0.5, 0.5, pytest.approx(2 / 3)]


def test_first_last_table_and_window_shrink():
    table, w = stats.first_last_table([A, D, N, A, A, A, D, D], 3)
    assert w == 3 and table.tolist() == [[1, 1], [1, 2]]
    _, w = stats.first_last_table([A] * 5, 24)
    assert w == 2


def _fisher_by_hand(a, b, c, d):
    """Two-sided Fisher p: sum of hypergeometric tables no more likely than the observed."""
    r1, c1, n = a + b, a + c, a + b + c + d

    def p(x):
        return math.comb(c1, x) * math.comb(n - c1, r1 - x) / math.comb(n, r1)

    observed = p(a)
    return sum(p(x) for x in range(max(0, r1 + c1 - n), min(r1, c1) + 1)
               if p(x) <= observed * (1 + 1e-7))


@pytest.mark.parametrize("table", [[[11, 12], [20, 3]], [[3, 1], [1, 3]], [[5, 0], [0, 5]]])
def test_fisher_matches_a_hand_computation(table):
    res = stats.fisher_2x2(np.array(table), "q")
    assert res.p_value == pytest.approx(_fisher_by_hand(*table[0], *table[1]), rel=1e-9)
    assert res.test == stats.FISHER and "Independent trials" in res.assumptions


def test_degenerate_inputs_are_reported_not_raised():
    assert "not run" in stats.fisher_2x2(np.array([[0, 0], [3, 4]]), "q").detail
    assert math.isnan(stats.kruskal([[1, 1], [1, 1]], "q").p_value)
    assert math.isnan(stats.mann_whitney([], [1.0], "q").p_value)
    assert math.isnan(stats.welch_t([1.0], [1.0, 2.0], "q").p_value)
    assert math.isnan(stats.wilcoxon_paired([1, 2], [1, 2], "q").p_value)
    assert math.isnan(stats.chi_square_independence([[3, 0], [4, 0]], "q").p_value)
    assert math.isnan(stats.chi_square_uniform([0, 0, 0], "q").p_value)


def test_chi_square_uniform_matches_the_formula():
    counts = [30, 20, 25, 25]
    res = stats.chi_square_uniform(counts, "q")
    assert res.statistic == pytest.approx(sum((c - 25) ** 2 / 25 for c in counts))  # = 2.0
    x = res.statistic  # chi-square survival function for 3 degrees of freedom, closed form
    assert res.p_value == pytest.approx(math.erfc(math.sqrt(x / 2))
                                        + math.sqrt(2 * x / math.pi) * math.exp(-x / 2))
    assert "expected 25.0" in res.detail
    assert "doubtful" in stats.chi_square_uniform([3, 1, 2, 2], "q").detail


def test_chi_square_independence_drops_empty_columns():
    res = stats.chi_square_independence([[10, 0, 20], [20, 0, 10]], "q")
    assert res.statistic == pytest.approx(60 * (10 * 10 - 20 * 20) ** 2 / (30 * 30 * 30 * 30))
    assert "df 1" in res.detail


def test_rank_and_t_tests_see_a_clear_shift():
    rng = np.random.default_rng(3)
    a, b = rng.normal(10, 1, 40), rng.normal(12, 1, 40)
    assert stats.mann_whitney(a, b, "q").p_value < 1e-6
    assert stats.welch_t(a, b, "q").p_value < 1e-6
    assert stats.kruskal([a, b, a], "q").p_value < 1e-6
    assert stats.mann_whitney(a, a + 1e-9, "q").p_value > 0.5


def test_wilcoxon_with_five_pairs_cannot_reach_005():
    res = stats.wilcoxon_paired([1, 2, 3, 4, 5], [2, 3, 4, 5, 6], "q")
    assert res.p_value == pytest.approx(2 / 2 ** 5)
    assert "0.0625 for 5 participants" in res.assumptions


def test_benjamini_hochberg_by_hand():
    q = stats.benjamini_hochberg([0.01, 0.04, float("nan"), 0.03])
    assert q[0] == pytest.approx(0.03) and q[1] == pytest.approx(0.04)
    assert q[3] == pytest.approx(0.04) and math.isnan(q[2])


def test_modes_keep_ties_and_levels_match_rounded_values():
    assert stats.modes([0.9, 1.1, 0.9, 1.1, 0.7]) == ((0.9, 1.1), 2)
    assert stats.modes([]) == ((), 0)
    counts, other = stats.level_counts([0.33333, 1, 0.037037, 0.5], [1, 1 / 3, 1 / 9, 1 / 27])
    assert counts == [1, 1, 0, 1] and other == 1


def test_describe_ignores_nan():
    d = stats.describe([1.0, float("nan"), 3.0, 2.0])
    assert d["n"] == 3 and d["mean"] == 2.0 and d["median"] == 2.0 and d["sd"] == 1.0
    assert stats.describe([])["n"] == 0


# --------------------------------------------------------------------------- trace measures


def _trace(force, rate=1000.0, t0=0.0):
    force = np.asarray(force, dtype=float)
    return Trace(time_s=t0 + np.arange(force.size) / rate, force_n=force)


def test_measure_trace_definitions():
    f = np.r_[np.full(150, 1.0), np.linspace(1, 21, 201), np.full(100, 3.0)]
    m = measure_trace(_trace(f, t0=5.0), 10.0, rest_window_s=0.1)
    first = np.flatnonzero(f >= 10.0)[0]
    assert m.reached and m.trigger_time_s == pytest.approx(first / 1000.0)  # from trace start
    assert m.max_force_n == 21.0 and m.min_force_n == 1.0 and m.resting_n == 1.0
    assert m.n_samples == f.size and m.duration_s == pytest.approx((f.size - 1) / 1000)


def test_target_reached_exactly_counts_and_never_reached_is_nan():
    assert measure_trace(_trace([1, 5, 10, 4]), 10.0, 0.1).trigger_time_s == pytest.approx(0.002)
    m = measure_trace(_trace([1, 5, 9.99, 4]), 10.0, 0.1)
    assert not m.reached and math.isnan(m.trigger_time_s) and m.max_force_n == 9.99


def test_resting_level_is_the_median_of_the_first_window():
    m = measure_trace(_trace(np.r_[1.0, np.full(99, 6.0), np.full(900, 1.0)]), 5.0, 0.1)
    assert m.resting_n == 6.0 and m.trigger_time_s == pytest.approx(0.001)
    # at 80 Hz the window holds 8 samples
    m = measure_trace(_trace(np.r_[np.full(8, 3.0), np.full(100, 1.0)], rate=80.0), 5.0, 0.1)
    assert m.resting_n == 3.0

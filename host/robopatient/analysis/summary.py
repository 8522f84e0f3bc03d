"""The whole analysis of a set of sessions, as plain tables (lists of dicts) and test results.

`summarise(sessions, config)` is pure: it reads nothing from disk and writes nothing, so the
report writer, the --json output and the tests all see the same numbers. Statistics use the
main trials only (pilot = familiarisation trials are listed and quality-checked, not counted).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from robopatient.analysis import stats
from robopatient.analysis.loading import AGREE, DISAGREE, Session
from robopatient.analysis.measures import AnalysedTrial, trial_records
from robopatient.analysis.quality import SKIPPED_FOLDER, QualityWarning, session_warnings
from robopatient.config import Config

COMBINATIONS = "amplitude x pitch combinations"


@dataclass
class Summary:
    config: Config
    sessions: list[Session]
    records: list[AnalysedTrial]  # every trial, pilots included
    voices: list[str]  # voices of the main sessions, in config order
    session_rows: list[dict] = field(default_factory=list)
    pooled: dict = field(default_factory=dict)
    voice_rows: list[dict] = field(default_factory=list)
    force_rows: list[dict] = field(default_factory=list)
    trigger_rows: list[dict] = field(default_factory=list)
    unreached: list[dict] = field(default_factory=list)
    action_rows: list[dict] = field(default_factory=list)
    mode_rows: list[dict] = field(default_factory=list)
    curves: dict[str, np.ndarray] = field(default_factory=dict)
    first_last_tables: dict[str, np.ndarray] = field(default_factory=dict)
    tests: list[stats.TestResult] = field(default_factory=list)
    q_values: list[float] = field(default_factory=list)
    warnings: list[QualityWarning] = field(default_factory=list)
    findings: list[str] = field(default_factory=list)
    key_tests: dict[str, stats.TestResult] = field(default_factory=dict)  # for the findings

    @property
    def main(self) -> list[AnalysedTrial]:
        return [r for r in self.records if not r.pilot]

    def of_voice(self, voice: str, records: list[AnalysedTrial] | None = None) -> list[AnalysedTrial]:
        return [r for r in (self.main if records is None else records) if r.voice == voice]

    def last_window(self) -> list[AnalysedTrial]:
        """The last `window_trials` main trials of each session."""
        w = self.config.analysis.window_trials
        sizes = {s.id: len(s.trials) for s in self.sessions}
        return [r for r in self.main if r.index >= sizes[r.session] - w]


def _num(x: float) -> float | None:
    """JSON has no NaN: missing numbers become null."""
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)


def _col(records: list[AnalysedTrial], name: str) -> np.ndarray:
    return np.array([getattr(r, name) for r in records], dtype=float)


def _rate_fields(r: stats.Rates) -> dict:
    return {"n_trials": r.n, "agree": r.agree, "disagree": r.disagree, "no_answer": r.no_answer,
            "agree_rate": r.agree_rate, "disagree_rate": r.disagree_rate,
            "no_answer_rate": r.no_answer_rate, "agree_rate_answered": r.agree_rate_answered}


def _first_last_test(table: np.ndarray, question: str) -> tuple[dict, stats.TestResult]:
    """table: [[agree, disagree] first, [agree, disagree] last] -> rates and Fisher test."""
    (a1, d1), (a2, d2) = (int(x) for x in table[0]), (int(x) for x in table[1])
    fields = {"first_agree_rate_answered": a1 / (a1 + d1) if a1 + d1 else math.nan,
              "last_agree_rate_answered": a2 / (a2 + d2) if a2 + d2 else math.nan}
    test = stats.fisher_2x2(table, question, f"first: {a1}/{a1 + d1} agree, "
                                             f"last: {a2}/{a2 + d2} agree (answered)")
    return fields, test


def _paired(s: Summary, key: str) -> tuple[list[float], list[float]]:
    """Per-participant values of a session-row column for the two voices (both heard)."""
    a, b = s.voices
    rows = {(r["participant"], r["voice"]): r[key] for r in s.session_rows if not r["pilot"]}
    both = sorted({p for p, _ in rows if (p, a) in rows and (p, b) in rows})
    return [rows[p, a] for p in both], [rows[p, b] for p in both]


# --------------------------------------------------------------------------- sections


def _sessions(s: Summary) -> None:
    w = s.config.analysis.window_trials
    by_session: dict[str, list[AnalysedTrial]] = {}
    for r in s.records:
        by_session.setdefault(r.session, []).append(r)
    for sess in s.sessions:
        recs = by_session.get(sess.id, [])
        choices = [r.choice for r in recs]
        row = {"session": sess.id, "participant": sess.participant, "voice": sess.voice,
               "pilot": sess.pilot, **_rate_fields(stats.rates(choices))}
        if not sess.pilot:
            table, n = stats.first_last_table(choices, w)
            fl, test = _first_last_test(table, f"{sess.id}: Agree rate, first vs last {n} trials")
            row.update(fl, window=n, fisher_p=test.p_value)
            s.first_last_tables[sess.id] = table
            s.tests.append(test)
            s.curves[sess.id] = stats.cumulative_agree(choices)
        row.update(mean_max_force_n=stats.describe(_col(recs, "max_force_n"))["mean"],
                   median_trigger_time_s=stats.describe(_col(recs, "trigger_time_s"))["median"],
                   n_unreached=sum(r.reached is False for r in recs),
                   median_resting_n=stats.describe(_col(recs, "resting_n"))["median"])
        s.session_rows.append(row)
        s.warnings.extend(session_warnings(sess, recs, s.config.analysis, s.config.signal.floor_n))


def _pooled(s: Summary) -> None:
    w = s.config.analysis.window_trials
    s.pooled = _rate_fields(stats.rates([r.choice for r in s.main]))
    voice_of = {x.id: x.voice for x in s.sessions}
    for name in ("all voices", *s.voices):
        # The per-session tables summed: the same trials as the per-session tests.
        table = sum((t for sid, t in s.first_last_tables.items() if name in ("all voices", voice_of[sid])),
                    np.zeros((2, 2), dtype=int))
        fields, test = _first_last_test(
            table, f"Pooled ({name}): Agree rate, first vs last {w} trials of each session")
        s.tests.append(test)
        if name == "all voices":
            s.pooled.update(fields, first_last_fisher_p=test.p_value)
            s.key_tests["first_last"] = test
    for v in s.voices:
        recs = s.of_voice(v)
        force = stats.describe(_col(recs, "max_force_n"))
        s.voice_rows.append({"voice": v, **_rate_fields(stats.rates([r.choice for r in recs])),
                             "mean_max_force_n": force["mean"],
                             "median_max_force_n": force["median"],
                             "median_trigger_time_s":
                                 stats.describe(_col(recs, "trigger_time_s"))["median"]})


def _force(s: Summary) -> None:
    targets = sorted({r.target_n for r in s.main})
    w = s.config.analysis.window_trials
    for subset, recs in (("all", s.main), (f"last {w}", s.last_window())):
        for v in s.voices:
            mine = s.of_voice(v, recs)
            for t in [*targets, None]:
                group = [r for r in mine if t is None or r.target_n == t]
                s.force_rows.append({"subset": subset, "voice": v,
                                     "target_n": "all" if t is None else t,
                                     **stats.describe(_col(group, "max_force_n"))})
    for v in s.voices:
        mine = s.of_voice(v)
        for t in [*targets, None]:
            group = [r for r in mine if t is None or r.target_n == t]
            s.trigger_rows.append({"voice": v, "target_n": "all" if t is None else t,
                                   **stats.describe(_col(group, "trigger_time_s"))})
        s.tests.append(stats.kruskal([_col([r for r in mine if r.target_n == t], "max_force_n")
                                      for t in targets],
                                     f"{v} voice: maximum force differs between targets"))
        s.tests.append(stats.chi_square_independence(
            [[sum(r.choice == c for r in mine if r.target_n == t) for c in (AGREE, DISAGREE)]
             for t in targets], f"{v} voice: Agree/Disagree proportions differ between targets"))
    s.unreached = [{"session": r.session, "pilot": r.pilot, "trial": r.trial,
                    "target_n": r.target_n, "max_force_n": r.max_force_n, "choice": r.choice}
                   for r in s.records if r.reached is False]


def _between_voices(s: Summary) -> None:
    if len(s.voices) != 2:
        return
    a, b = s.voices
    ra, rb = s.of_voice(a), s.of_voice(b)
    vs = f"{a} vs {b} voice"
    s.key_tests["force_welch"] = stats.welch_t(_col(ra, "max_force_n"), _col(rb, "max_force_n"),
                                               f"{vs}: mean maximum force (pooled trials)")
    s.tests.append(s.key_tests["force_welch"])
    s.tests.append(stats.mann_whitney(_col(ra, "max_force_n"), _col(rb, "max_force_n"),
                                      f"{vs}: maximum force (pooled trials)"))
    for t in sorted({r.target_n for r in s.main}):
        s.tests.append(stats.mann_whitney(
            _col([r for r in ra if r.target_n == t], "max_force_n"),
            _col([r for r in rb if r.target_n == t], "max_force_n"),
            f"{vs}: maximum force at the {t:g} N target"))
    last, w = s.last_window(), s.config.analysis.window_trials
    s.tests.append(stats.mann_whitney(_col(s.of_voice(a, last), "max_force_n"),
                                      _col(s.of_voice(b, last), "max_force_n"),
                                      f"{vs}: maximum force, last {w} trials of each session"))
    s.tests.append(stats.mann_whitney(_col(ra, "trigger_time_s"), _col(rb, "trigger_time_s"),
                                      f"{vs}: trigger time (trials that reached the target)"))
    s.tests.append(stats.fisher_2x2(
        [[sum(r.choice == c for r in grp) for c in (AGREE, DISAGREE)] for grp in (ra, rb)],
        f"{vs}: Agree rate among answered trials (pooled)"))
    # Paired by participant: the honest test for a within-participant factor (voice).
    for key, what in (("mean_max_force_n", "mean maximum force"),
                      ("agree_rate_answered", "Agree rate among answered trials")):
        s.tests.append(stats.wilcoxon_paired(*_paired(s, key),
                                             f"{vs}: {what}, paired by participant"))
        s.key_tests.setdefault("force_paired", s.tests[-1])


def _actions(s: Summary) -> None:
    amps, pitches = s.config.learning.amplitudes, s.config.learning.pitches
    groups = [("all voices", s.main), *((v, s.of_voice(v)) for v in s.voices)]
    for name, recs in groups:
        a_counts, a_other = stats.level_counts([r.amplitude for r in recs], amps)
        p_counts, p_other = stats.level_counts([r.pitch for r in recs], pitches)
        for kind, levels, counts, other in (("amplitude", amps, a_counts, a_other),
                                            ("pitch", pitches, p_counts, p_other)):
            s.action_rows += [{"voices": name, "kind": kind, "level": f"{lv:.4g}", "count": c}
                              for lv, c in zip(levels, counts)]
            if other:
                s.action_rows.append({"voices": name, "kind": kind, "level": "other",
                                      "count": other})
        combo = _combo_counts(recs, amps, pitches)
        s.action_rows += [{"voices": name, "kind": "amplitude x pitch",
                           "level": f"{amps[i]:.4g} x {pitches[j]:.4g}", "count": int(combo[i, j])}
                          for i in range(len(amps)) for j in range(len(pitches))]
        if name == "all voices":
            uniform: list[tuple[str, npt.ArrayLike]] = [
                ("amplitude levels", a_counts), ("pitch levels", p_counts), (COMBINATIONS, combo.ravel())]
            for kind, tally in uniform:
                s.tests.append(stats.chi_square_uniform(
                    tally, f"Pooled: the {np.size(tally)} {kind} are equally likely"))
            s.key_tests["actions_uniform"] = s.tests[-1]
    for sess in s.sessions:
        if not sess.pilot:
            recs = [r for r in s.main if r.session == sess.id]
            s.tests.append(stats.chi_square_uniform(
                _combo_counts(recs, amps, pitches).ravel(),
                f"{sess.id}: the {len(amps) * len(pitches)} {COMBINATIONS} are equally likely"))


def _combo_counts(recs: list[AnalysedTrial], amps: list[float], pitches: list[float]) -> np.ndarray:
    out = np.zeros((len(amps), len(pitches)), dtype=int)
    for r in recs:
        ia, ip = stats.level_index(r.amplitude, amps), stats.level_index(r.pitch, pitches)
        if ia is not None and ip is not None:
            out[ia, ip] += 1
    return out


def _modes(s: Summary) -> None:
    targets = sorted({r.target_n for r in s.main})
    units = [(v, None) for v in s.voices] + [(sess.voice, sess.id) for sess in s.sessions
                                             if not sess.pilot]
    for voice, sid in units:
        for t in targets:
            agreed = [r for r in s.main if r.voice == voice and r.target_n == t
                      and r.choice == AGREE and (sid is None or r.session == sid)]
            amp_modes, amp_n = stats.modes([round(r.amplitude, 6) for r in agreed])
            pitch_modes, pitch_n = stats.modes([round(r.pitch, 6) for r in agreed])
            s.mode_rows.append({"session": sid or f"all {voice}", "voice": voice, "target_n": t,
                                "n_agree": len(agreed),
                                "amplitude_modes": list(amp_modes), "amplitude_mode_count": amp_n,
                                "pitch_modes": list(pitch_modes), "pitch_mode_count": pitch_n})


# --------------------------------------------------------------------------- findings


def _p(p: float) -> str:
    return "n/a" if math.isnan(p) else ("< 0.001" if p < 0.001 else f"{p:.3f}")


def _verdict(p: float, alpha: float) -> str:
    if math.isnan(p):
        return "not testable"
    return f"significant at {alpha:g}" if p < alpha else f"not significant at {alpha:g}"


def _findings(s: Summary) -> None:
    alpha, w = s.config.analysis.alpha, s.config.analysis.window_trials
    p = s.pooled
    s.findings.append(
        f"Over {p['n_trials']} main trials: Agree {p['agree_rate']:.1%}, Disagree "
        f"{p['disagree_rate']:.1%}, no answer {p['no_answer_rate']:.1%} (no answer is its own "
        f"category; among answered trials Agree is {p['agree_rate_answered']:.1%}).")
    fl = s.key_tests["first_last"]
    if not math.isnan(p["first_agree_rate_answered"]):
        trend = ("higher" if p["last_agree_rate_answered"] > p["first_agree_rate_answered"]
                 else "not higher")
        s.findings.append(
            f"Agree rate among answered trials, first vs last {w} trials of each session: "
            f"{p['first_agree_rate_answered']:.1%} vs {p['last_agree_rate_answered']:.1%} "
            f"({trend} at the end; Fisher p {_p(fl.p_value)}, {_verdict(fl.p_value, alpha)}). "
            "An agent that learns the participant's preference should raise it.")
    if len(s.voice_rows) == 2:
        va, vb = s.voice_rows
        welch, paired = s.key_tests["force_welch"], s.key_tests["force_paired"]
        mean_a, mean_b = _paired(s, "mean_max_force_n")
        harder = sum(x > y for x, y in zip(mean_a, mean_b))
        s.findings.append(
            f"Mean maximum force: {va['voice']} {va['mean_max_force_n']:.1f} N, {vb['voice']} "
            f"{vb['mean_max_force_n']:.1f} N (Welch p {_p(welch.p_value)} over pooled trials, "
            f"{_verdict(welch.p_value, alpha)}; paired by participant: Wilcoxon p "
            f"{_p(paired.p_value)}, {_verdict(paired.p_value, alpha)}). {harder} of {len(mean_a)} "
            f"participants pressed harder on average with the {va['voice']} voice.")
    trig = stats.describe(_col(s.main, "trigger_time_s"))
    n_unreached = sum(r.reached is False for r in s.main)
    s.findings.append(
        f"Median trigger time (first sample at or above the target) {trig['median']:.3f} s; "
        f"{n_unreached} of {len(s.main)} main trials never reached their target.")
    overshoot = [r.max_force_n / r.target_n for r in s.main if r.reached and r.target_n > 0]
    if overshoot:
        s.findings.append(f"Median maximum force is {np.median(overshoot):.1f} x the target "
                          "force: participants kept pressing well past the point where the "
                          "sound played.")
    combo = s.key_tests["actions_uniform"]
    if not math.isnan(combo.p_value):
        s.findings.append(
            f"Actions: chi-square test of uniformity over the amplitude x pitch combinations "
            f"p {_p(combo.p_value)} ({_verdict(combo.p_value, alpha)}): "
            + ("consistent with uniformly random actions." if combo.p_value >= alpha
               else "the agent preferred some actions."))


def _exclusions(s: Summary, skipped: list[str]) -> None:
    """Say up front what was left out of every number below, and why."""
    excluded = sum(len(x.excluded) for x in s.sessions)
    if excluded:
        s.findings.append(f"{excluded} trials excluded from every statistic: their table row or "
                          "trace holds a non-finite number (nan or inf); each is listed under "
                          "data-quality warnings with its file and line.")
    if skipped:
        s.findings.append(f"{len(skipped)} folders skipped: trial traces without an experiment "
                          "table (listed under data-quality warnings).")
    s.warnings.extend(QualityWarning(SKIPPED_FOLDER, "", (), text) for text in skipped)


def summarise(sessions: list[Session], config: Config, skipped: Sequence[str] = ()) -> Summary:
    """The analysis of `sessions`; `skipped`: folders that could not be read (from load_paths)."""
    known = config.session.voices
    voices = sorted({s.voice for s in sessions if not s.pilot},
                    key=lambda v: (known.index(v) if v in known else len(known), v))
    s = Summary(config, sessions, trial_records(sessions, config.analysis.rest_window_s), voices)
    _exclusions(s, list(skipped))
    _sessions(s)
    if s.main:
        _pooled(s)
        _force(s)
        _between_voices(s)
        _actions(s)
        _modes(s)
        _findings(s)
    s.q_values = stats.benjamini_hochberg([t.p_value for t in s.tests])
    return s


# --------------------------------------------------------------------------- JSON


def headline(s: Summary) -> dict:
    """The --json summary: the numbers a closing note or a regression check needs."""
    def clean(d: dict) -> dict:
        return {k: _num(v) if isinstance(v, float) else v for k, v in d.items()}

    by_voice = {r["voice"]: r for r in s.voice_rows}
    return {
        "n_sessions": sum(not x.pilot for x in s.sessions),
        "n_pilot_sessions": sum(x.pilot for x in s.sessions),
        "n_main_trials": len(s.main),
        "n_excluded_trials": sum(len(x.excluded) for x in s.sessions),
        "pooled": clean(s.pooled),
        "mean_max_force_n": {v: _num(r["mean_max_force_n"]) for v, r in by_voice.items()},
        "median_max_force_n": {v: _num(r["median_max_force_n"]) for v, r in by_voice.items()},
        "median_trigger_time_s": _num(stats.describe(_col(s.main, "trigger_time_s"))["median"]),
        "median_trigger_time_s_by_voice": {v: _num(r["median_trigger_time_s"])
                                           for v, r in by_voice.items()},
        "sessions": {r["session"]: clean({k: v for k, v in r.items() if k != "session"})
                     for r in s.session_rows},
        "unreached": [clean(u) for u in s.unreached if not u["pilot"]],
        "warnings": [w.message for w in s.warnings],
        "tests": [{"test": t.test, "question": t.question, "statistic_name": t.statistic_name,
                   "statistic": _num(t.statistic), "p": _num(t.p_value), "q_bh": _num(q),
                   "n": t.n, "detail": t.detail} for t, q in zip(s.tests, s.q_values)],
        "findings": s.findings,
    }

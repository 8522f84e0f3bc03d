"""`robopatient bench learn`: agents against simulated participants.

For every agent x participant, `--reps` independent sessions of `--trials` trials. Reported per
agent and participant: the mean model P(Agree) of the chosen sounds, the normalised score
(agent - random_p) / (oracle_p - random_p) with a 95 % interval over repetitions, P(stop rule met
within the trials), median trials to the stop rule;
per agent the mean over participants with a 95 % interval (over repetitions, each repetition
averaged over participants), the participants' range, and median wall times of `act` and of
the `feedback` calls that ran an update. Sample efficiency: the normalised score over the first
and over the last `WINDOW_TRIALS` trials (each normalised by the oracle and random P(Agree) of
those trials), and the median trials until the agent has settled near the best sound (at
least 8 of the last 10 chosen sounds within `NEAR_BEST` of the best P(Agree) at their force;
sessions that never do count as not reached, so the median can be "never"). PPO agents add
their update diagnostics (approximate KL, clip fraction, entropy, policy and value loss) to
the JSON.

Population prior: `--prior PATH...` (a `robopatient.prior/1` file, or participant files and
folders to build one from) adds `<name>+prior` for every agent that can start from one.
`--cv lopo` (leave one participant out) is the number every learning choice is judged by: each
participant file is scored by agents whose prior holds nobody of that person (neither voice,
neither model variant); without `--prior` the prior of a fold is built from the other
participants' files.

Seeds: repetition r of participant P uses SeedSequence([seed, crc32(P.id + model), r]) for both the
agent and the participant's answers, the same for every agent (common random numbers), so
results do not depend on --workers or on which other participants or agents are in the run.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import zlib
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from robopatient.config import ConfigError, LearningConfig, load_config
from robopatient.errors import RobopatientError
from robopatient.files import to_json
from robopatient.learning.actions import action_space
from robopatient.learning.factory import AGENT_NAMES, PRIOR_AGENTS, make_agent
from robopatient.learning.participants import FileParticipant, ParticipantFileError, load_participant, participant_files
from robopatient.learning.prior import Prior, PriorFileError, held_out_priors, prior_from_paths
from robopatient.learning.simulate import per_trial_normalisers, run_episode, trial_schedule
from robopatient.progress import progress
from robopatient.verdicts import Target, attach, exit_status, judge, lines

LATE_TRIALS = 20
WINDOW_TRIALS = 30  # sample efficiency: first and last 30 trials
NEAR_BEST = 0.02  # P(Agree) within this of the best sound counts as "found it"
PRIOR_SUFFIX = "+prior"
DIAGNOSTICS = ("approx_kl", "clip_fraction", "entropy", "policy_loss", "value_loss")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--participants", nargs="+", required=True, metavar="PATH",
                        help="robopatient.participant/1 files, or folders of them")
    parser.add_argument("--agent", "--agents", dest="agents", default=",".join(AGENT_NAMES), metavar="AGENTS",
                        help=f"comma-separated, from {','.join(AGENT_NAMES)} (default: all; --agents: the old "
                             "spelling)")
    parser.add_argument("--trials", type=int, default=120, help="trials per simulated session")
    parser.add_argument("--reps", type=int, default=200, help="repetitions per agent and participant")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first repetition")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--config", help="TOML file overriding the [learning] defaults")
    parser.add_argument("--prior", nargs="+", metavar="PATH",
                        help="a population prior file, or participant files/folders to build one from; "
                             f"adds <agent>{PRIOR_SUFFIX} for {', '.join(PRIOR_AGENTS)}")
    parser.add_argument("--cv", choices=("none", "lopo"), default="none",
                        help="lopo: leave one participant out - each participant is scored with a prior "
                             "built without them (default prior: the other --participants)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("--plot", metavar="DIR", help="write learning curves (PNG) into DIR")


# --------------------------------------------------------------------------- one job


@dataclass
class Job:
    agent: str  # an agent name, or <name>+prior
    path: str
    reps: range
    trials: int
    seed: int
    config: LearningConfig
    prior: Prior | None = None  # the prior this participant may be scored with


def near_best_at(p_agree: np.ndarray, best: np.ndarray, window: int = 10, need: int = 8) -> int | None:
    """1-based trial at which >= `need` of the last `window` choices were within NEAR_BEST of the best."""
    near = np.convolve((best - p_agree <= NEAR_BEST).astype(int), np.ones(window, int))[:len(p_agree)]
    hits = np.flatnonzero(near >= need)
    return int(hits[0]) + 1 if hits.size else None


def participant_key(p: FileParticipant) -> str:
    return f"{p.id}.{p.model}" if p.model else p.id


def run_job(job: Job) -> dict[str, Any]:
    """Run the repetitions `job.reps` of one agent on one participant (in a worker)."""
    torch.set_num_threads(1)  # tiny networks: one thread is fastest, and two workers share 2 cores
    participant = load_participant(job.path)
    space = action_space(job.config)
    salt = zlib.crc32(participant_key(participant).encode())
    name = job.agent.removesuffix(PRIOR_SUFFIX)
    prior = job.prior if job.agent.endswith(PRIOR_SUFFIX) else None
    p_agree, best, mean, stop_at, near_at, act_s, update_s, diag = [], [], [], [], [], [], [], []
    for r in job.reps:
        agent_seed, answer_seed = np.random.SeedSequence([job.seed, salt, r]).generate_state(2)
        rng = np.random.default_rng(answer_seed)
        schedule = trial_schedule(participant, job.trials, rng)
        b, m = per_trial_normalisers(participant, schedule, space)
        agent = make_agent(job.config, int(agent_seed), name, prior)
        result = run_episode(agent, participant, schedule, job.config, rng, timed=True)
        p_agree.append(result.p_agree)
        best.append(b)
        mean.append(m)
        stop_at.append(result.stop_at)
        near_at.append(near_best_at(result.p_agree, b))
        act_s.extend(result.act_s)
        update_s.extend(result.update_s)
        diag.append([[d[k] for k in DIAGNOSTICS] for d in result.diagnostics])
    return {"agent": job.agent, "key": participant_key(participant), "p_agree": np.array(p_agree),
            "best": np.array(best), "mean": np.array(mean), "stop_at": stop_at, "near_at": near_at,
            "act_s": act_s, "update_s": update_s, "diagnostics": diag}


# --------------------------------------------------------------------------- summaries


def _ci95(values: np.ndarray) -> list[float]:
    m = float(np.mean(values))
    half = 1.96 * float(np.std(values, ddof=1)) / np.sqrt(len(values)) if len(values) > 1 else float("nan")
    return [m - half, m + half]


def _window_score(p_agree: np.ndarray, best: np.ndarray, mean: np.ndarray, sl: slice) -> np.ndarray:
    """Per repetition: normalised score over the trials `sl` (their own oracle and random)."""
    return (p_agree[:, sl].mean(1) - mean[:, sl].mean(1)) / (best[:, sl].mean(1) - mean[:, sl].mean(1))


def _median_trials(values: list[int | None], trials: int) -> float | None:
    """Median with "never" above every trial; None if the median itself is never."""
    m = float(np.median([trials + 1 if v is None else v for v in values]))
    return None if m > trials else m


def summarise_participant(parts: list[dict[str, Any]]) -> tuple[dict[str, Any], dict[str, np.ndarray], np.ndarray]:
    p_agree, best, mean = (np.concatenate([p[k] for p in parts]) for k in ("p_agree", "best", "mean"))
    stop_at = [s for p in parts for s in p["stop_at"]]
    near_at = [s for p in parts for s in p["near_at"]]
    n = p_agree.shape[1]
    w, late = min(WINDOW_TRIALS, n), min(LATE_TRIALS, n)
    oracle, rand = best.mean(1), mean.mean(1)
    scores = {"whole": _window_score(p_agree, best, mean, slice(None)),
              "first": _window_score(p_agree, best, mean, slice(0, w)),
              "last": _window_score(p_agree, best, mean, slice(n - w, None)),
              "late": _window_score(p_agree, best, mean, slice(n - late, None))}
    curves = (p_agree - rand[:, None]) / (oracle - rand)[:, None]  # per-trial normalised score
    stopped = [s for s in stop_at if s is not None]
    return ({"mean_p_agree": float(p_agree.mean()), "oracle_p": float(oracle.mean()),
             "random_p": float(rand.mean()), "normalized_score": float(scores["whole"].mean()),
             "ci95": _ci95(scores["whole"]), "late_normalized_score": float(scores["late"].mean()),
             "first30_normalized_score": float(scores["first"].mean()),
             "last30_normalized_score": float(scores["last"].mean()),
             "median_trials_to_near_best": _median_trials(near_at, n),
             "p_near_best": sum(v is not None for v in near_at) / len(near_at),
             "p_stop": len(stopped) / len(stop_at),
             "median_trials_to_stop": float(np.median(stopped)) if stopped else None,
             "reps": len(stop_at)}, scores, curves.mean(0))


def summarise_diagnostics(mine: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Mean of each update diagnostic over all updates, and per update number (1, 2, ...)."""
    runs = [np.array(run, float) for r in mine for run in r["diagnostics"] if len(run)]
    if not runs:
        return None
    every = np.concatenate(runs)
    longest = max(len(run) for run in runs)
    by_update = [np.mean([run[i] for run in runs if len(run) > i], axis=0) for i in range(longest)]
    return {"mean": {k: float(v) for k, v in zip(DIAGNOSTICS, every.mean(0))},
            "by_update": {k: [round(float(u[j]), 6) for u in by_update] for j, k in enumerate(DIAGNOSTICS)}}


def summarise(results: list[dict[str, Any]], agents: list[str], keys: list[str]) -> tuple[dict, dict]:
    out: dict[str, Any] = {"agents": {}}
    curves: dict[str, dict[str, np.ndarray]] = {}
    for agent in agents:
        mine = [r for r in results if r["agent"] == agent]
        per, per_scores, curves[agent] = {}, [], {}
        for key in keys:
            summary, scores, curve = summarise_participant([r for r in mine if r["key"] == key])
            per[key] = summary
            per_scores.append(scores)
            curves[agent][key] = curve
        # each repetition averaged over participants: the intervals are over repetitions
        by_rep = {w: np.mean([s[w] for s in per_scores], axis=0) for w in ("whole", "first", "last")}
        means = [per[k]["normalized_score"] for k in keys]
        stopped = [s for r in mine for s in r["stop_at"] if s is not None]
        near = [s for r in mine for s in r["near_at"]]
        act = [t for r in mine for t in r["act_s"]]
        upd = [t for r in mine for t in r["update_s"]]
        out["agents"][agent] = {
            "mean_normalized_score": float(np.mean(means)), "ci95": _ci95(by_rep["whole"]),
            "participant_range": [float(min(means)), float(max(means))],
            "first30_normalized_score": float(by_rep["first"].mean()), "first30_ci95": _ci95(by_rep["first"]),
            "last30_normalized_score": float(by_rep["last"].mean()), "last30_ci95": _ci95(by_rep["last"]),
            "late_normalized_score": float(np.mean([per[k]["late_normalized_score"] for k in keys])),
            "median_trials_to_near_best": _median_trials(near, len(curves[agent][keys[0]])),
            "p_near_best": float(np.mean([v is not None for v in near])),
            "p_stop": float(np.mean([per[k]["p_stop"] for k in keys])),
            "median_trials_to_stop": float(np.median(stopped)) if stopped else None,
            "act_ms_median": float(np.median(act) * 1e3) if act else None,
            "update_ms_median": float(np.median(upd) * 1e3) if upd else None,
            "updates": len(upd), "ppo_diagnostics": summarise_diagnostics(mine), "per_participant": per}
    return out, curves


def format_table(summary: dict[str, Any], keys: list[str]) -> str:
    def num(v: float | None, fmt: str, none: str = "-") -> str:
        return none if v is None else format(v, fmt)

    def ci(v: list[float]) -> str:
        return f"[{v[0]:6.3f},{v[1]:6.3f}]"
    agents = summary["agents"]
    w = max(12, *(len(n) for n in agents))
    lines = [f"{'agent':<{w}} {'score':>6} {'95% CI':>15} {'min..max particip.':>19} {'first30':>7} "
             f"{'95% CI':>15} {'last30':>6} {'95% CI':>15} {'near best':>9} {'P(stop)':>7} {'med stop':>8} "
             f"{'act ms':>7} {'update ms':>9}"]
    for name, a in agents.items():
        pmin, pmax = a["participant_range"]
        lines.append(f"{name:<{w}} {a['mean_normalized_score']:6.3f} {ci(a['ci95'])} "
                     f"{pmin:9.3f}..{pmax:<8.3f} {a['first30_normalized_score']:7.3f} {ci(a['first30_ci95'])} "
                     f"{a['last30_normalized_score']:6.3f} {ci(a['last30_ci95'])} "
                     f"{num(a['median_trials_to_near_best'], '9.0f', '    never')} {a['p_stop']:7.2f} "
                     f"{num(a['median_trials_to_stop'], '8.0f')} {num(a['act_ms_median'], '7.3f')} "
                     f"{num(a['update_ms_median'], '9.3f')}")
    lines.append("")
    lines.append("near best: median trials until 8 of the last 10 sounds are within "
                 f"{NEAR_BEST} of the best P(Agree)")
    lines.append("per participant: normalised score (first 30, last 30 trials)")
    lines.append(f"{'participant':<26} " + " ".join(f"{n:>22}" for n in agents))
    for key in keys:
        cells = []
        for a in agents.values():
            p = a["per_participant"][key]
            cells.append(f"{p['normalized_score']:6.3f} ({p['first30_normalized_score']:6.3f},"
                         f"{p['last30_normalized_score']:6.3f})")
        lines.append(f"{key:<26} " + " ".join(f"{c:>22}" for c in cells))
    return "\n".join(lines)


def write_plots(curves: dict[str, dict[str, np.ndarray]], keys: list[str], folder: Path) -> list[Path]:
    import matplotlib  # noqa: PLC0415 - only with --plot

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    folder.mkdir(parents=True, exist_ok=True)

    def smooth(y: np.ndarray, w: int = 10) -> np.ndarray:
        return np.convolve(y, np.ones(w) / w, mode="valid")

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for agent, per in curves.items():
        y = smooth(np.mean([per[k] for k in keys], axis=0))
        ax.plot(np.arange(len(y)) + 10, y, label=agent)
    ax.axhline(0, color="grey", lw=0.8)
    ax.axhline(1, color="grey", lw=0.8, ls="--")
    ax.set(xlabel="trial", ylabel="normalised score (10-trial mean)",
           title=f"learning curves, mean over {len(keys)} participants")
    ax.legend()
    paths = [folder / "learning_curves.png"]
    fig.savefig(paths[0], dpi=120, bbox_inches="tight")
    plt.close(fig)

    cols = 4
    rows = -(-len(keys) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False, sharey=True)
    for ax, key in zip(axes.flat, keys):
        for agent, per in curves.items():
            y = smooth(per[key])
            ax.plot(np.arange(len(y)) + 10, y, label=agent)
        ax.axhline(0, color="grey", lw=0.8)
        ax.set_title(key, fontsize=9)
    for ax in list(axes.flat)[len(keys):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.supxlabel("trial")
    fig.supylabel("normalised score (10-trial mean)")
    paths.append(folder / "learning_curves_per_participant.png")
    fig.savefig(paths[1], dpi=100, bbox_inches="tight")
    plt.close(fig)
    return paths


# --------------------------------------------------------------------------- command


def run(args: argparse.Namespace) -> int:
    def fail(message: str) -> int:
        print(f"robopatient bench learn: {message}", file=sys.stderr)
        return 2
    agents = [a.strip() for a in args.agents.split(",") if a.strip()]
    unknown = [a for a in agents if a.removesuffix(PRIOR_SUFFIX) not in AGENT_NAMES
               or (a.endswith(PRIOR_SUFFIX) and a.removesuffix(PRIOR_SUFFIX) not in PRIOR_AGENTS)]
    if unknown or not agents:
        return fail(f"unknown agent(s) {unknown}; expected from {', '.join(AGENT_NAMES)} "
                    f"(or <agent>{PRIOR_SUFFIX} for {', '.join(PRIOR_AGENTS)})")
    if args.trials < 1 or args.reps < 1 or args.workers < 1:
        return fail("--trials, --reps and --workers must be >= 1")
    try:
        # The bench hands each agent its prior itself: a learning.prior in --config would leak the
        # held-out participant into the plain agents.
        config = dataclasses.replace(load_config(args.config).learning, prior="")
        files = participant_files(args.participants)
        if not files:
            raise ParticipantFileError(args.participants[0], "<file>", "no participant files found")
        participants = [load_participant(f) for f in files]  # validate all before running any
        prior = None
        if args.prior or args.cv == "lopo":
            prior = prior_from_paths(args.prior or [str(f) for f in files])
            if not any(a.endswith(PRIOR_SUFFIX) for a in agents):  # else: just the ones asked for
                agents += [a + PRIOR_SUFFIX for a in agents if a in PRIOR_AGENTS]
        elif any(a.endswith(PRIOR_SUFFIX) for a in agents):
            return fail(f"agents named <agent>{PRIOR_SUFFIX} need --prior or --cv lopo")
        for agent in agents:  # a bad preset or a prior of another grid fails here, not in a worker
            make_agent(config, 0, agent.removesuffix(PRIOR_SUFFIX), prior if agent.endswith(PRIOR_SUFFIX) else None)
    except (ConfigError, ParticipantFileError, PriorFileError) as exc:
        return fail(str(exc))
    keys = [participant_key(p) for p in participants]
    if len(set(keys)) != len(keys):
        return fail(f"participants named twice: {sorted(k for k in keys if keys.count(k) > 1)}")
    try:
        scored_with = held_out_priors(prior, participants) if args.cv == "lopo" else [prior] * len(files)
        priors = dict(zip(map(str, files), scored_with))
    except RobopatientError as exc:  # a prior that cannot be held out (one person)
        return fail(str(exc))
    # Chunks of repetitions keep both workers busy to the end without many tiny jobs.
    chunk = max(1, min(args.reps, -(-args.reps // (4 * args.workers))))
    jobs = [Job(agent, str(f), range(start, min(start + chunk, args.reps)), args.trials, args.seed, config,
                priors[str(f)]) for agent in agents for f in files for start in range(0, args.reps, chunk)]
    t0 = time.perf_counter()
    if args.workers == 1:
        results = [run_job(j) for j in progress(jobs, total=len(jobs), desc="bench learn", unit="job")]
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            results = list(progress(pool.map(run_job, jobs), total=len(jobs), desc="bench learn", unit="job"))
    wall = time.perf_counter() - t0
    summary, curves = summarise(results, agents, keys)
    summary["run"] = {"participants": [str(f) for f in files], "trials": args.trials, "reps": args.reps,
                      "seed": args.seed, "workers": args.workers, "cv": args.cv, "wall_s": round(wall, 1),
                      "prior": None if prior is None else {"path": prior.path, "sha256": prior.sha256,
                                                           "persons": prior.persons}}
    if args.plot:
        summary["run"]["plots"] = [str(p) for p in write_plots(curves, keys, Path(args.plot))]
    learners = [a for a in agents if a.removesuffix(PRIOR_SUFFIX) != "random"]
    verdicts = judge({f"{a}: normalized score, 95% CI low": summary["agents"][a]["ci95"][0] for a in learners},
                     [Target(f"{a}: normalized score, 95% CI low", ">", 0.0, "",
                             "it learns: better than choosing at random (score 0), over the repetitions")
                      for a in learners])
    attach(summary, verdicts)
    if args.json:
        print(to_json(summary, indent=1))  # strict JSON: a non-finite measure is null
    else:
        cv = ", leave one participant out" if args.cv == "lopo" else ""
        print(f"{len(files)} participants x {args.reps} reps x {args.trials} trials, seed {args.seed}, "
              f"{args.workers} worker(s){cv}, {wall:.0f} s\n")
        print(format_table(summary, keys))
        if args.plot:
            print("\nplots: " + ", ".join(summary["run"]["plots"]))
        print("\n".join(["", *lines(verdicts)]))
    return exit_status(verdicts, args)

"""`robopatient bench learn`: agents against simulated participants.

For every agent x participant, `--reps` independent sessions of `--trials` trials. Reported per
agent and participant: the mean model P(Agree) of the chosen sounds, the normalised score
(agent - random_p) / (oracle_p - random_p) with a 95 % interval over repetitions, the same score
over the last 20 trials, P(stop rule met within the trials), median trials to the stop rule;
per agent the mean over participants with a 95 % interval (over repetitions, each repetition
averaged over participants), the participants' range, and median wall times of `act` and of
the `feedback` calls that ran an update.

Seeds: repetition r of participant P uses SeedSequence([seed, crc32(P.id + model), r]) for both the
agent and the participant's answers, the same for every agent (common random numbers), so
results do not depend on --workers or on which other participants or agents are in the run.
"""

from __future__ import annotations

import argparse
import json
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
from robopatient.learning.actions import action_space
from robopatient.learning.agents import AGENT_NAMES, make_agent
from robopatient.learning.participants import FileParticipant, ParticipantFileError, load_participant, participant_files
from robopatient.learning.simulate import normalisers, run_episode, trial_schedule

LATE_TRIALS = 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--participants", nargs="+", required=True, metavar="PATH",
                        help="robopatient.participant/1 files, or folders of them")
    parser.add_argument("--agents", default=",".join(AGENT_NAMES),
                        help=f"comma-separated, from {','.join(AGENT_NAMES)} (default: all)")
    parser.add_argument("--trials", type=int, default=120)
    parser.add_argument("--reps", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--config", help="TOML file overriding the [learning] defaults")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("--plot", metavar="DIR", help="write learning curves (PNG) into DIR")


# --------------------------------------------------------------------------- one job


@dataclass
class Job:
    agent: str
    path: str
    reps: range
    trials: int
    seed: int
    config: LearningConfig


def participant_key(p: FileParticipant) -> str:
    return f"{p.id}.{p.model}" if p.model else p.id


def run_job(job: Job) -> dict[str, Any]:
    """Run the repetitions `job.reps` of one agent on one participant (in a worker)."""
    torch.set_num_threads(1)  # tiny networks: one thread is fastest, and two workers share 2 cores
    participant = load_participant(job.path)
    space = action_space(job.config)
    salt = zlib.crc32(participant_key(participant).encode())
    p_agree, stop_at, act_s, update_s, oracle, rand = [], [], [], [], [], []
    for r in job.reps:
        agent_seed, answer_seed = np.random.SeedSequence([job.seed, salt, r]).generate_state(2)
        rng = np.random.default_rng(answer_seed)
        schedule = trial_schedule(participant, job.trials, rng)
        o, rp = normalisers(participant, schedule, space)
        agent = make_agent(job.config, int(agent_seed), job.agent)
        result = run_episode(agent, participant, schedule, job.config, rng, timed=True)
        p_agree.append(result.p_agree)
        stop_at.append(result.stop_at)
        act_s.extend(result.act_s)
        update_s.extend(result.update_s)
        oracle.append(o)
        rand.append(rp)
    return {"agent": job.agent, "key": participant_key(participant), "p_agree": np.array(p_agree),
            "stop_at": stop_at, "act_s": act_s, "update_s": update_s, "oracle": np.array(oracle),
            "random": np.array(rand)}


# --------------------------------------------------------------------------- summaries


def _ci95(values: np.ndarray) -> list[float]:
    m = float(np.mean(values))
    half = 1.96 * float(np.std(values, ddof=1)) / np.sqrt(len(values)) if len(values) > 1 else float("nan")
    return [m - half, m + half]


def summarise_participant(parts: list[dict[str, Any]]) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    p_agree = np.concatenate([p["p_agree"] for p in parts])
    oracle = np.concatenate([p["oracle"] for p in parts])
    rand = np.concatenate([p["random"] for p in parts])
    stop_at = [s for p in parts for s in p["stop_at"]]
    span = oracle - rand
    scores = (p_agree.mean(1) - rand) / span
    late = (p_agree[:, -LATE_TRIALS:].mean(1) - rand) / span
    curves = (p_agree - rand[:, None]) / span[:, None]  # per-trial normalised score
    stopped = [s for s in stop_at if s is not None]
    return ({"mean_p_agree": float(p_agree.mean()), "oracle_p": float(oracle.mean()),
             "random_p": float(rand.mean()), "normalized_score": float(scores.mean()),
             "ci95": _ci95(scores), "late_normalized_score": float(late.mean()),
             "p_stop": len(stopped) / len(stop_at),
             "median_trials_to_stop": float(np.median(stopped)) if stopped else None,
             "reps": len(stop_at)}, scores, curves.mean(0))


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
        by_rep = np.mean(per_scores, axis=0)  # each repetition averaged over participants
        means = [per[k]["normalized_score"] for k in keys]
        stopped = [s for r in mine for s in r["stop_at"] if s is not None]
        act = [t for r in mine for t in r["act_s"]]
        upd = [t for r in mine for t in r["update_s"]]
        out["agents"][agent] = {
            "mean_normalized_score": float(np.mean(means)), "ci95": _ci95(by_rep),
            "participant_range": [float(min(means)), float(max(means))],
            "late_normalized_score": float(np.mean([per[k]["late_normalized_score"] for k in keys])),
            "p_stop": float(np.mean([per[k]["p_stop"] for k in keys])),
            "median_trials_to_stop": float(np.median(stopped)) if stopped else None,
            "act_ms_median": float(np.median(act) * 1e3) if act else None,
            "update_ms_median": float(np.median(upd) * 1e3) if upd else None,
            "updates": len(upd), "per_participant": per}
    return out, curves


def format_table(summary: dict[str, Any], keys: list[str]) -> str:
    def num(v: float | None, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)
    agents = summary["agents"]
    lines = [f"{'agent':<12} {'score':>6} {'95% CI':>15} {'min..max particip.':>19} {'last20':>6} "
             f"{'P(stop)':>7} {'med stop':>8} {'act ms':>7} {'update ms':>9}"]
    for name, a in agents.items():
        lo, hi = a["ci95"]
        pmin, pmax = a["participant_range"]
        lines.append(f"{name:<12} {a['mean_normalized_score']:6.3f} [{lo:6.3f},{hi:6.3f}] "
                     f"{pmin:9.3f}..{pmax:<8.3f} {a['late_normalized_score']:6.3f} {a['p_stop']:7.2f} "
                     f"{num(a['median_trials_to_stop'], '8.0f')} {num(a['act_ms_median'], '7.3f')} "
                     f"{num(a['update_ms_median'], '9.3f')}")
    lines.append("")
    lines.append("per participant: normalised score (P(stop), median trials to stop)")
    lines.append(f"{'participant':<26} " + " ".join(f"{n:>20}" for n in agents))
    for key in keys:
        cells = []
        for a in agents.values():
            p = a["per_participant"][key]
            cells.append(f"{p['normalized_score']:6.3f} ({p['p_stop']:.2f}, {num(p['median_trials_to_stop'], '3.0f')})")
        lines.append(f"{key:<26} " + " ".join(f"{c:>20}" for c in cells))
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
    agents = [a.strip() for a in args.agents.split(",") if a.strip()]
    unknown = [a for a in agents if a not in AGENT_NAMES]
    if unknown or not agents:
        print(f"robopatient bench learn: unknown agent(s) {unknown}; expected from {', '.join(AGENT_NAMES)}",
              file=sys.stderr)
        return 2
    if args.trials < 1 or args.reps < 1 or args.workers < 1:
        print("robopatient bench learn: --trials, --reps and --workers must be >= 1", file=sys.stderr)
        return 2
    try:
        config = load_config(args.config).learning
        files = participant_files(args.participants)
        if not files:
            raise ParticipantFileError(args.participants[0], "<file>", "no participant files found")
        participants = [load_participant(f) for f in files]  # validate all before running any
        for agent in agents:
            make_agent(config, 0, agent)  # a bad preset fails here, not in a worker
    except (ConfigError, ParticipantFileError) as exc:
        print(f"robopatient bench learn: {exc}", file=sys.stderr)
        return 2
    keys = [participant_key(p) for p in participants]
    if len(set(keys)) != len(keys):
        print(f"robopatient bench learn: participants named twice: {sorted(k for k in keys if keys.count(k) > 1)}",
              file=sys.stderr)
        return 2
    # Chunks of repetitions keep both workers busy to the end without many tiny jobs.
    chunk = max(1, min(args.reps, -(-args.reps // (4 * args.workers))))
    jobs = [Job(agent, str(f), range(start, min(start + chunk, args.reps)), args.trials, args.seed, config)
            for agent in agents for f in files for start in range(0, args.reps, chunk)]
    t0 = time.perf_counter()
    if args.workers == 1:
        results = [run_job(j) for j in jobs]
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            results = list(pool.map(run_job, jobs))
    wall = time.perf_counter() - t0
    summary, curves = summarise(results, agents, keys)
    summary["run"] = {"participants": [str(f) for f in files], "trials": args.trials, "reps": args.reps,
                      "seed": args.seed, "workers": args.workers, "wall_s": round(wall, 1)}
    if args.plot:
        summary["run"]["plots"] = [str(p) for p in write_plots(curves, keys, Path(args.plot))]
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"{len(files)} participants x {args.reps} reps x {args.trials} trials, seed {args.seed}, "
              f"{args.workers} worker(s), {wall:.0f} s\n")
        print(format_table(summary, keys))
        if args.plot:
            print("\nplots: " + ", ".join(summary["run"]["plots"]))
    return 0

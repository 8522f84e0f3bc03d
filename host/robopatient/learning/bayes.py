"""Agent `bayes`: a Bayesian logistic model of P(Agree | force, amplitude, pitch), chosen by Bayes-UCB.

Model (per voice; the agent is made per participant and voice): logit P(Agree) = w . x(f, a, p)
with features, over the grid's levels (amplitude in dB and pitch mapped to -1..1, force f the
normalised observation):
  bias, f, f^2                       - how agreeable the participant is at each force
  A_1..A_n-1, P_1..P_n-1             - one effect per level of each axis, written in orthogonal
                                       polynomials (degree 1 = trend, 2 = curvature, ...) of RMS 1
  A_1 P_1                            - amplitude x pitch
  f A_1, f A_2, f P_1, f P_2         - preferences that move with force
Prior: independent normals, mean 0 for every effect (the start leans towards no sound), sds
`effect_sd` (trends), `curvature_sd` (higher degrees and A_1 P_1), `interaction_sd` (force terms).
With a population prior the effect sds are the spread of the members' fitted coefficients
(root mean square over persons, so a loud-liking and a quiet-liking person both widen the
amplitude trend) - their size, not their sign - plus `prior_min_sd`.

Posterior: Laplace (the mode by Newton's method from the previous mode, covariance = inverse
Hessian there), refitted on all answers after each one. No-answers teach nothing.
Choice: the sound maximising posterior mean logit + z x posterior sd at the trial's force; for
the first `cover_trials` answers only among sounds whose amplitude level and pitch level have
been answered least, so that the middle levels are heard before the model commits to a corner.
Optionally (`level_bonus` > 0) every sound's score gains bonus / (1 + answers at its amplitude
level) + bonus / (1 + answers at its pitch level): a softer cover that keeps coming back to
levels the model has written off (middle optima), at a cost where the best sound is a corner.

Hand-written (numpy, ~14 parameters): no well-kept library does an incremental Laplace fit of a
logistic model with a per-coefficient Gaussian prior in well under a millisecond.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robopatient.config import ConfigError, LearningConfig
from robopatient.learning.actions import ActionSpace, amplitude_to_db
from robopatient.learning.agent import Agent, Decision
from robopatient.learning.observation import normalise_force
from robopatient.learning.prior import Prior

_NEWTON_STEPS = 50
_NEWTON_TOL = 1e-10
_BIAS_SD, _FORCE_SD = 2.0, 1.0  # agreeableness, not preference: wide


def _coords(values: list[float]) -> np.ndarray:
    """Grid levels -> -1..1 (0 for a single level)."""
    v = np.asarray(values, float)
    span = v.max() - v.min()
    return 2.0 * (v - v.min()) / span - 1.0 if span > 0 else np.zeros_like(v)


def level_basis(coords: np.ndarray) -> np.ndarray:
    """[level][degree 1..n-1]: orthogonal polynomials over the levels, each of RMS 1 over them;
    together with a constant they give every level an effect of its own."""
    n = len(coords)
    q, r = np.linalg.qr(np.vander(coords, n, increasing=True))
    q = q * np.where(np.diag(r) < 0, -1.0, 1.0)  # degree k rises with the coordinate's k-th power
    return q[:, 1:] * math.sqrt(n)


class Features:
    """x(f, sound) for every sound of a grid, and which prior sd each feature takes."""

    def __init__(self, space: ActionSpace):
        amp = level_basis(_coords([amplitude_to_db(a) for a in space.amplitudes]))
        pitch = level_basis(_coords(list(space.pitches)))
        i_amp, i_pitch = np.divmod(np.arange(space.n), len(space.pitches))
        a, p = amp[i_amp], pitch[i_pitch]  # [sound][degree]
        cross = a[:, :1] * p[:, :1]
        # the sound part of x: effects that do not, and effects that do, scale with force
        self.static = np.hstack([a, p, cross])
        self.moving = np.hstack([a[:, :2], p[:, :2]])
        self.groups = (["bias", "force", "force"] + ["trend" if k == 0 else "curvature" for k in range(a.shape[1])]
                       + ["trend" if k == 0 else "curvature" for k in range(p.shape[1])]
                       + ["curvature"] * cross.shape[1] + ["interaction"] * self.moving.shape[1])
        self.size = len(self.groups)

    def of(self, f: float) -> np.ndarray:
        """[sound][feature] at normalised force f."""
        n = len(self.static)
        return np.hstack([np.ones((n, 1)), np.full((n, 1), f), np.full((n, 1), f * f), self.static,
                          f * self.moving])


def _log_posterior(w: np.ndarray, x: np.ndarray, y: np.ndarray, mean0: np.ndarray, prec0: np.ndarray) -> float:
    z = x @ w
    # log sigmoid(z) = -log(1 + e^-z), stable for both signs
    return float(np.sum(y * -np.logaddexp(0.0, -z) + (1 - y) * -np.logaddexp(0.0, z))
                 - 0.5 * np.sum(prec0 * (w - mean0) ** 2))


def laplace_fit(x: np.ndarray, y: np.ndarray, mean0: np.ndarray, prec0: np.ndarray,
                start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mode, covariance) of the logistic posterior with prior N(mean0, diag(1/prec0)):
    damped Newton from `start` (the previous mode: one or two steps per new answer)."""
    w = start.copy()
    value = _log_posterior(w, x, y, mean0, prec0)
    for _ in range(_NEWTON_STEPS):
        p = 1.0 / (1.0 + np.exp(-(x @ w)))
        grad = x.T @ (y - p) - prec0 * (w - mean0)
        hess = (x.T * (p * (1 - p))) @ x + np.diag(prec0)
        step = np.linalg.solve(hess, grad)
        for _ in range(30):  # halve until the log posterior does not fall (Newton can overshoot)
            new = _log_posterior(w + step, x, y, mean0, prec0)
            if new >= value - 1e-12:
                break
            step = step / 2
        w, value = w + step, new
        if np.max(np.abs(step)) < _NEWTON_TOL:
            break
    p = 1.0 / (1.0 + np.exp(-(x @ w)))
    hess = (x.T * (p * (1 - p))) @ x + np.diag(prec0)
    return w, np.linalg.inv(hess)


def population_spread(prior: Prior, features: Features, space: ActionSpace,
                      config: LearningConfig) -> tuple[np.ndarray, float]:
    """(RMS over persons of each member's fitted coefficient, mean bias): the members' tables
    fitted by least squares in logit with this model's features."""
    forces = list(prior.forces_n)
    x = np.vstack([features.of(normalise_force(f, config)) for f in forces])
    persons: dict[str, list[np.ndarray]] = {}
    for m in prior.members:
        table = Prior(prior.forces_n, prior.amplitudes, prior.pitches, (m,)).grid_table(
            forces, list(space.amplitudes), list(space.pitches))
        p = np.clip(table.reshape(-1), 1e-3, 1 - 1e-3)
        coef = np.linalg.lstsq(x, np.log(p / (1 - p)), rcond=None)[0]
        persons.setdefault(m.person, []).append(coef)
    squares = np.mean([np.mean([c ** 2 for c in cs], axis=0) for cs in persons.values()], axis=0)
    bias = float(np.mean([np.mean([c[0] for c in cs]) for cs in persons.values()]))
    return np.sqrt(squares), bias


class BayesAgent(Agent):
    kind = "bayes"

    def __init__(self, config: LearningConfig, seed: int, name: str = "bayes", prior: Prior | None = None):
        if config.action_space != "discrete":
            raise ConfigError("agent 'bayes' needs learning.action_space = 'discrete'")
        super().__init__(config, seed, name)
        self.hp = config.bayes
        self.features = Features(self.space)
        sds = {"bias": _BIAS_SD, "force": _FORCE_SD, "trend": self.hp.effect_sd,
               "curvature": self.hp.curvature_sd, "interaction": self.hp.interaction_sd}
        sd = np.array([sds[g] for g in self.features.groups])
        self.mean0 = np.zeros(self.features.size)
        if prior is not None:
            spread, bias = population_spread(prior, self.features, self.space, config)
            effect = np.array([g not in ("bias", "force") for g in self.features.groups])
            sd = np.where(effect, np.sqrt(spread ** 2 + self.hp.prior_min_sd ** 2), sd)
            self.mean0[0] = bias  # how agreeable people are; no sound is favoured
            self.prior_source = prior.source()
        # a zero sd (an effect switched off) becomes a huge precision: pinned at its mean
        self.prec0 = 1.0 / np.maximum(sd, 1e-6) ** 2
        self.w = self.mean0.copy()
        self.cov = np.diag(1.0 / self.prec0)
        self.actions: list[int] = []  # answered trials: sound, normalised force, Agree 1 / Disagree 0
        self.forces: list[float] = []
        self.agree: list[float] = []
        self.no_answers = 0
        self.rng = np.random.default_rng(self.seed)

    # ------------------------------------------------------------------ the model

    def _latent(self, f: float) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and sd of each sound's logit at normalised force f."""
        x = self.features.of(f)
        return x @ self.w, np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", x, self.cov, x), 0.0))

    def _allowed(self) -> np.ndarray:
        """Sounds the rule may choose now: all, or while covering the levels, the sounds whose
        amplitude and pitch levels have been answered least."""
        if len(self.actions) >= self.hp.cover_trials:
            return np.ones(self.space.n, bool)
        ca, cp = self._level_counts()
        return np.outer(ca == ca.min(), cp == cp.min()).reshape(-1)

    def _level_counts(self) -> tuple[np.ndarray, np.ndarray]:
        """Answers so far at each amplitude level and at each pitch level."""
        n_amp, n_pitch = self.space.shape
        i_amp, i_pitch = np.divmod(np.asarray(self.actions, int), n_pitch)
        return np.bincount(i_amp, minlength=n_amp), np.bincount(i_pitch, minlength=n_pitch)

    def _level_bonus(self) -> np.ndarray | float:
        """[sound]: the information bonus of its amplitude and pitch levels (fewer answers, more)."""
        if self.hp.level_bonus == 0:
            return 0.0
        ca, cp = self._level_counts()
        return self.hp.level_bonus * np.add.outer(1.0 / (1.0 + ca), 1.0 / (1.0 + cp)).reshape(-1)

    def _ucb_choices(self, f: float) -> np.ndarray:
        """The sounds with the highest optimistic score at f (more than one only on a tie)."""
        mean, sd = self._latent(f)
        score = np.where(self._allowed(), mean + self.hp.z * sd + self._level_bonus(), -np.inf)
        return np.flatnonzero(score >= score.max() - 1e-12)

    def _probs(self, f: float) -> np.ndarray:
        probs = np.zeros(self.space.n)
        best = self._ucb_choices(f)
        probs[best] = 1.0 / len(best)
        return probs

    # ------------------------------------------------------------------ Agent

    def _choose(self, obs: np.ndarray) -> Decision:
        f = float(obs[0])
        best = self._ucb_choices(f)
        a = int(best[self.rng.integers(len(best))]) if len(best) > 1 else int(best[0])
        probs = np.zeros(self.space.n)
        probs[best] = 1.0 / len(best)
        amp, pitch = self.space.values(a)
        return Decision(obs, amp, pitch, a, None, probs, math.log(probs[a]), float("nan"))

    def _learn(self, decision: Decision, reward: float) -> bool:
        c = self.config
        if reward == c.reward_agree or reward == c.reward_disagree:
            y = 1.0 if reward == c.reward_agree else 0.0
        else:  # no answer: says nothing about the sound
            self.no_answers += 1
            return False
        assert decision.action is not None  # checked by Agent.feedback
        self.actions.append(int(decision.action))
        self.forces.append(float(decision.obs[0]))
        self.agree.append(y)
        self._refit()
        return True

    def _refit(self) -> None:
        x = np.vstack([self.features.of(f)[a] for a, f in zip(self.actions, self.forces)])
        self.w, self.cov = laplace_fit(x, np.asarray(self.agree), self.mean0, self.prec0, self.w)

    def policy_table(self, forces: list[float]) -> np.ndarray:
        obs = self.observations(forces)
        return np.stack([self._probs(float(o[0])).reshape(self.space.shape) for o in obs])

    def _best_actions(self, forces, table):
        """The sound with the highest posterior mean P(Agree) at each force (no optimism)."""
        out = []
        for o in self.observations(forces):
            a = int(np.argmax(self._latent(float(o[0]))[0]))
            out.append((a, *self.space.values(a)))
        return out

    def p_agree_table(self, force: float) -> np.ndarray:
        """[sound]: posterior mean P(Agree) at `force` (N), by the probit approximation."""
        mean, sd = self._latent(float(self.observations([force])[0][0]))
        return 1.0 / (1.0 + np.exp(-mean / np.sqrt(1.0 + math.pi * sd ** 2 / 8.0)))

    def _p_agree_estimates(self, forces, best):
        return [float(self.p_agree_table(f)[a]) for f, (a, _, _) in zip(forces, best)]

    # ------------------------------------------------------------------ state

    def _settings(self) -> dict[str, Any]:
        return {**{k: getattr(self.hp, k) for k in ("z", "effect_sd", "curvature_sd", "interaction_sd",
                                                     "cover_trials", "level_bonus", "prior_min_sd")},
                "amplitudes": list(self.space.amplitudes), "pitches": list(self.space.pitches)}

    def state_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "name": self.name, "seed": self.seed, "settings": self._settings(),
                "mean0": self.mean0.tolist(), "prec0": self.prec0.tolist(), "w": self.w.tolist(),
                "cov": self.cov.tolist(), "actions": list(self.actions), "forces": list(self.forces),
                "agree": list(self.agree), "no_answers": self.no_answers,
                "rng": self.rng.bit_generator.state, "prior_source": self.prior_source}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._check_state(state, self.kind)
        if state.get("settings") != self._settings():
            raise ValueError(f"state was saved with other settings of agent 'bayes': {state.get('settings')} "
                             f"(now {self._settings()})")
        d = self.features.size
        arrays = {k: np.asarray(state[k], float) for k in ("mean0", "prec0", "w", "cov")}
        shapes = {"mean0": (d,), "prec0": (d,), "w": (d,), "cov": (d, d)}
        for k, arr in arrays.items():
            if arr.shape != shapes[k] or not np.all(np.isfinite(arr)):
                raise ValueError(f"state field {k!r}: expected {shapes[k]} finite numbers, got shape {arr.shape}")
        actions, forces, agree = list(state["actions"]), list(state["forces"]), list(state["agree"])
        if not (len(actions) == len(forces) == len(agree)) or \
                any(not isinstance(a, int) or not 0 <= a < self.space.n for a in actions) or \
                any(v not in (0.0, 1.0) for v in agree):
            raise ValueError("state's answered trials are inconsistent (sounds, forces, answers)")
        self.mean0, self.prec0, self.w, self.cov = (arrays[k] for k in ("mean0", "prec0", "w", "cov"))
        self.actions, self.forces, self.agree = [int(a) for a in actions], [float(f) for f in forces], \
            [float(v) for v in agree]
        self.no_answers = int(state["no_answers"])
        self.rng.bit_generator.state = state["rng"]
        self.prior_source = state.get("prior_source")

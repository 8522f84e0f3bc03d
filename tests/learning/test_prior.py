"""The population prior: its file, how it is built from study data, how agents start from it,
and that it never stops an agent from learning a participant unlike the population."""

import dataclasses
import hashlib
import json
import re

import numpy as np
import pytest

from robopatient import cli
from robopatient.config import ConfigError, LearningConfig
from robopatient.learning import ParametricParticipant, action_space, make_agent
from robopatient.learning.prior import (
    Member,
    PriorFileError,
    build_prior,
    fit_additive,
    load_prior,
    person_of,
    save_prior,
)
from robopatient.learning.simulate import run_episode, trial_schedule

C = LearningConfig()
GRID = ((5.0, 10.0, 15.0, 20.0), tuple(C.amplitudes), tuple(C.pitches))


def _member(person: str, voice: str, best_amp: int, level: float = 0.8) -> Member:
    table = np.full((4, 4, 4), 0.3)
    table[:, best_amp, :] = level
    return Member(person, voice, (f"{person}_{voice}",), None, table)


def test_person_of_strips_the_voice():
    assert person_of("S5_Male", "male") == "S5"
    assert person_of("P7-female", "female") == "P7"
    assert person_of("S5", "male") == "S5"


def test_population_weighs_each_person_once_and_without_drops_a_person():
    prior = build_prior([_member("A", "male", 0), _member("A", "female", 0), _member("B", "male", 3)], GRID)
    assert prior.persons == ["A", "B"]
    assert prior.p_agree[0, 0, 0] == pytest.approx((0.8 + 0.3) / 2)  # A's two voices count as one person
    left = prior.without("B")
    assert left.persons == ["A"] and left.p_agree[0, 0, 0] == pytest.approx(0.8)
    assert left.without("A") is None


def test_save_and_load_round_trip_with_hash(tmp_path):
    prior = build_prior([_member("A", "male", 1), _member("B", "male", 2)], GRID)
    path = tmp_path / "p.json"
    digest = save_prior(prior, path)
    loaded = load_prior(path)
    assert loaded.sha256 == digest == hashlib.sha256(path.read_bytes()).hexdigest()
    assert np.allclose(loaded.p_agree, prior.p_agree, atol=1e-6) and loaded.persons == ["A", "B"]
    assert json.loads(path.read_text())["schema"] == "robopatient.prior/1"


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(schema="robopatient.prior/0"), "schema"),
    (lambda d: d.update(pitches=[0.7, 0.7, 1.1, 1.3]), "pitches"),
    (lambda d: d["members"][0].update(p_agree=[[0.5]]), "members[0].p_agree"),
    (lambda d: d["members"][0]["p_agree"][0][0].__setitem__(0, 1.5), "members[0].p_agree"),
    (lambda d: d["members"][0].update(n_answers=-3), "members[0].n_answers"),
    (lambda d: d.update(members=[]), "members"),
])
def test_bad_prior_files_name_the_field(tmp_path, edit, field):
    path = tmp_path / "p.json"
    save_prior(build_prior([_member("A", "male", 1)], GRID), path)
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))
    with pytest.raises(PriorFileError, match=re.escape(f"field '{field}'")):
        load_prior(path)


def test_unreadable_prior_is_a_config_error_for_the_agent(tmp_path):
    (tmp_path / "bad.json").write_bytes(b"\x80not json")
    for path in (tmp_path / "bad.json", tmp_path / "missing.json"):
        with pytest.raises(ConfigError, match="learning.prior"):
            make_agent(dataclasses.replace(C, prior=str(path)), 0, "interactive")


def test_fit_additive_recovers_a_clear_amplitude_effect():
    rng = np.random.default_rng(0)
    n = 400
    f = rng.choice(GRID[0], n)
    a_idx, p_idx = rng.integers(4, size=n), rng.integers(4, size=n)
    truth = np.array([0.2, 0.4, 0.6, 0.8])[a_idx]
    agree = rng.random(n) < truth
    table = fit_additive(f, np.array(GRID[1])[a_idx], np.array(GRID[2])[p_idx], agree, GRID)
    amp = table.mean(axis=(0, 2))
    assert np.all(np.diff(amp) > 0) and abs(amp[0] - 0.2) < 0.1 and abs(amp[3] - 0.8) < 0.1


def test_agents_start_from_the_prior():
    prior = build_prior([_member("A", "male", 2), _member("B", "male", 2)], GRID)
    obs = make_agent(C, 0, "interactive").observations([12.5])  # normalised force 0: V = the bias
    c = dataclasses.replace(C, thompson_prior_strength=4.0,
                            interactive=dataclasses.replace(C.interactive, prior_logit_scale=2.0),
                            paper=dataclasses.replace(C.paper, prior_logit_scale=2.0))
    for name in ("interactive", "paper", "thompson"):
        plain, primed = make_agent(c, 0, name), make_agent(c, 0, name, prior)
        assert plain.prior_source is None and "2 persons" in primed.prior_source["label"]
        # the prior's favourite amplitude level is more likely than under the plain agent
        p_plain = plain.policy_table([10.0])[0].sum(axis=1)[2]
        p_primed = primed.policy_table([10.0])[0].sum(axis=1)[2]
        assert p_primed > p_plain + 0.05, (name, p_plain, p_primed)
    import torch
    critic = make_agent(C, 0, "interactive", prior).critic  # by default the critic starts from it
    with torch.no_grad():
        v = float(critic(torch.from_numpy(obs))[0, 0])
    assert v == pytest.approx(prior.p_agree.mean(), abs=0.05)  # the population's mean reward


def test_a_prior_the_agent_cannot_use_is_refused():
    prior = build_prior([_member("A", "male", 2)], GRID)
    with pytest.raises(ConfigError, match="cannot start from a population prior"):
        make_agent(C, 0, "random", prior)
    with pytest.raises(ConfigError, match="learning.prior"):
        make_agent(dataclasses.replace(C, pitches=[0.8, 1.0, 1.2, 1.4]), 0, "interactive", prior)


@pytest.mark.slow
def test_learn_prior_from_participants_reference_logs_and_sessions(participants_dir, study_data, tmp_path, capsys):
    out = tmp_path / "prior.json"
    assert cli.main(["learn", "prior", "--from", str(participants_dir), str(study_data / "S7"),
                     "--out", str(out)]) == 0
    prior = load_prior(out)
    assert prior.persons == ["S4", "S5", "S6", "S7"]
    s5 = [m for m in prior.members if m.person == "S5"]
    assert {m.voice for m in s5} == {"male", "female"} and all(len(m.sources) == 2 for m in s5)
    s7 = [m for m in prior.members if m.person == "S7"]
    assert len(s7) == 2 and all(m.n_answers and m.n_answers > 80 for m in s7)
    assert prior.sha256 in capsys.readouterr().out
    # a project session folder (imported from the reference format) gives the same person
    folder = tmp_path / "sessions"
    assert cli.main(["session", "import", str(study_data / "S8"), "--out", str(folder)]) == 0
    out2 = tmp_path / "prior2.json"
    assert cli.main(["learn", "prior", "--from", str(folder), "--out", str(out2)]) == 0
    out3 = tmp_path / "prior3.json"
    assert cli.main(["learn", "prior", "--from", str(study_data / "S8"), "--out", str(out3)]) == 0
    from_session = {m.voice: m for m in load_prior(out2).members}
    from_reference = {m.voice: m for m in load_prior(out3).members}
    assert set(from_session) == set(from_reference) == {"male", "female"}
    for voice, m in from_session.items():
        assert m.person == "S8" and m.n_answers == from_reference[voice].n_answers > 60
        assert np.allclose(m.p_agree, from_reference[voice].p_agree, atol=1e-4)


def test_learn_prior_bad_input(tmp_path, capsys):
    assert cli.main(["learn", "prior", "--from", str(tmp_path / "nothing"), "--out", str(tmp_path / "p.json")]) == 2
    assert "no such file" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert cli.main(["learn", "prior", "--from", str(tmp_path / "empty"), "--out", str(tmp_path / "p.json")]) == 2
    assert "no participant files" in capsys.readouterr().err
    assert not (tmp_path / "p.json").exists()


def _population_prior(participants_dir):
    from robopatient.learning.prior import prior_from_paths
    return prior_from_paths([str(participants_dir)])


@pytest.mark.slow
@pytest.mark.parametrize("logit_scale", [C.interactive.prior_logit_scale, 2.0])  # the default; a policy start
def test_the_prior_never_makes_the_agent_ignore_a_participant_unlike_the_population(participants_dir, logit_scale):
    c = dataclasses.replace(C, interactive=dataclasses.replace(C.interactive, prior_logit_scale=logit_scale))
    prior = _population_prior(participants_dir)
    space = action_space(C)
    table = prior.grid_table(None, list(C.amplitudes), list(C.pitches))
    worst = int(np.argmin(table))  # the population's worst sound
    assert worst == int(np.argmin(prior.safe_scores(list(C.amplitudes), list(C.pitches))))  # the policy's too
    amp, pitch = space.values(worst)
    unlike = ParametricParticipant(id="unlike", pitch_at=(pitch, pitch),
                                   amplitude_db_at=(20 * np.log10(amp),) * 2, slope=6.0, lapse=0.05)
    assert max(range(16), key=lambda a: unlike.p_agree(10.0, *space.values(a))) == worst
    ok = []
    for seed in range(20):
        rng = np.random.default_rng(20_000 + seed)
        schedule = trial_schedule(unlike, 120, rng)
        oracle = np.mean([unlike.p_agree(f, amp, pitch) for f in schedule[-20:]])
        res = run_episode(make_agent(c, seed, "interactive", prior), unlike, schedule, c, rng)
        ok.append(res.p_agree[-20:].mean() >= 0.8 * oracle)
    assert np.mean(ok) >= 0.8, ok


def test_by_default_the_prior_gives_the_policy_no_direction_and_leaves_thompson_alone():
    prior = build_prior([_member("A", "male", 2)], GRID)
    plain, primed = make_agent(C, 3, "thompson"), make_agent(C, 3, "thompson", prior)
    assert np.allclose(plain.policy_table([5.0, 20.0]), primed.policy_table([5.0, 20.0]))
    primed = make_agent(C, 3, "interactive", prior)
    # it learns along the population's directions, but starts (near) uniform, favouring nothing
    assert np.allclose(primed.policy_table([5.0, 20.0]), 1 / 16, rtol=0.1)
    assert primed.prior_source is not None  # recorded: the session says where it started


def test_effect_bases_put_the_populations_split_first_and_slow_nothing():
    # half the persons like the loudest sound best, half the quietest: opposite preferences, one shape
    loud, quiet = _member("A", "male", 0), _member("B", "male", 3)
    bases = build_prior([loud, quiet], GRID).effect_bases(list(C.amplitudes), list(C.pitches), 3.0)
    amp, pitch = bases
    norms = np.linalg.norm(amp, axis=0)
    lead = amp[:, np.argmax(norms)] / norms.max()
    assert norms.max() == pytest.approx(3.0) and np.all(norms >= 1.0 - 1e-9)
    assert abs(lead @ np.array([1.0, -1 / 3, -1 / 3, -1 / 3]) / np.linalg.norm([1, -1 / 3, -1 / 3, -1 / 3])) > 0.6
    assert abs(lead @ np.array([-1 / 3, -1 / 3, -1 / 3, 1.0]) / np.linalg.norm([1, -1 / 3, -1 / 3, -1 / 3])) > 0.6
    assert np.linalg.matrix_rank(amp) == 4  # every preference stays reachable
    assert np.allclose(np.linalg.norm(pitch, axis=0), 1.0)  # nobody differed in pitch: no direction is favoured


def test_a_resumed_agent_keeps_the_basis_it_learned_in():
    first = build_prior([_member("A", "male", 0), _member("B", "male", 3)], GRID)
    other = build_prior([_member("A", "male", 1), _member("B", "male", 2)], GRID)
    agent = make_agent(C, 5, "interactive", first)
    for _ in range(5):
        d = agent.act(agent.observations([10.0])[0])
        agent.feedback(d, 1.0 if d.amplitude == 1.0 else 0.0)
    resumed = make_agent(C, 5, "interactive", other)
    resumed.load_state_dict(agent.state_dict())
    assert np.allclose(resumed.policy_table([5.0, 20.0]), agent.policy_table([5.0, 20.0]))


def test_a_state_saved_before_the_prior_settings_existed_still_resumes():
    agent = make_agent(C, 5, "interactive")
    state = agent.state_dict()
    state["preset"] = {k: v for k, v in state["preset"].items() if not k.startswith("prior_shape") and k != "prior_lr"}
    del state["head_basis"]
    make_agent(C, 5, "interactive").load_state_dict(state)
    changed = dict(state, preset=dict(state["preset"], lr=0.5))
    with pytest.raises(ValueError, match="other hyper-parameters"):
        make_agent(C, 5, "interactive").load_state_dict(changed)


@pytest.mark.slow
def test_learning_along_the_populations_split_finds_the_best_loudness_sooner():
    # earlier persons split on loud vs quiet; the new one likes quiet: the shaped agent leans the
    # right way within the first 30 answers more often than the same agent with no prior
    prior = build_prior([_member("A", "male", 0), _member("B", "male", 3)], GRID)
    quiet = ParametricParticipant(id="quiet", pitch_at=(1.0, 1.0), amplitude_db_at=(20 * np.log10(1 / 27),) * 2,
                                  slope=3.0, lapse=0.05)
    first30 = {}
    for label, p in (("plain", None), ("shaped", prior)):
        scores = []
        for seed in range(24):
            rng = np.random.default_rng(30_000 + seed)
            schedule = trial_schedule(quiet, 30, rng)
            scores.append(run_episode(make_agent(C, seed, "interactive", p), quiet, schedule, C, rng).p_agree.mean())
        first30[label] = float(np.mean(scores))
    assert first30["shaped"] > first30["plain"] + 0.02, first30

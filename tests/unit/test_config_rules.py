"""Rules that relate several keys live with the schema and run in the loader: `robopatient config
--config FILE` refuses what any command would refuse, naming the keys; sections are frozen."""

from __future__ import annotations

import dataclasses

import pytest

from robopatient import cli
from robopatient.config import Config, ConfigError, check_config, config_from_dict, load_config

# The three files a command used to refuse only once it ran, while `config --config` said "valid".
REFUSED_LATE = {
    "stop rule": ("[learning]\nstop_window = 8\nstop_min_agree = 9\n",
                  "learning.stop_min_agree, learning.stop_window: 9 Agree answers can never come in the last 8"),
    "force bands": ("[teaching]\nlight_max_n = 25.0\ndeep_min_n = 20.0\n",
                    "teaching.light_max_n, teaching.deep_min_n: the force bands must not overlap"),
    "pain levels": ("[teaching]\nlevels = [50.0, 40.0, 70.0]\n",
                    "teaching.levels: 3 increasing pain values (mild, moderate, severe), got [50.0, 40.0, 70.0]"),
}
# A command that uses each file (each would otherwise start an exam or a session).
USERS = {
    "stop rule": ["session", "run", "--fast", "--autopilot", "parametric", "--participant", "P1", "--out", "OUT"],
    "force bands": ["teach", "run", "--case", "normal", "--fast", "--out", "OUT"],
    "pain levels": ["teach", "run", "--case", "normal", "--fast", "--out", "OUT"],
}


@pytest.mark.parametrize("name", REFUSED_LATE)
def test_config_check_refuses_what_a_command_refuses_naming_the_keys(tmp_path, capsys, name):
    text, message = REFUSED_LATE[name]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert cli.main(["config", "--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and str(path) in err and "valid" not in err
    out = tmp_path / "out"
    args = [a.replace("OUT", str(out)) for a in USERS[name]]
    assert cli.main([*args, "--config", str(path)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()  # refused before a folder was made


def test_a_file_within_every_rule_is_valid(tmp_path, capsys):
    path = tmp_path / "good.toml"
    path.write_text("[learning]\nstop_window = 8\nstop_min_agree = 8\n[teaching]\nlevels = [10.0, 40.0, 90.0]\n"
                    "light_max_n = 12.0\ndeep_min_n = 12.5\n")
    assert cli.main(["config", "--config", str(path)]) == 0
    assert "is valid" in capsys.readouterr().out


RULES = [  # (values, the keys and reason the message must give)
    ({"learning": {"stop_window": 3, "stop_min_agree": 4}}, "learning.stop_min_agree, learning.stop_window: "),
    ({"learning": {"paper": {"window": 8, "update_every": 16}}},
     "learning.paper.window, learning.paper.update_every: a window of 8 must be 0 or >= update_every (16)"),
    ({"learning": {"pitch_range": [1.3, 0.7]}}, "learning.pitch_range: expected [low, high] with low < high"),
    ({"learning": {"amplitude_db_range": [-3.0, -3.0]}}, "learning.amplitude_db_range: expected [low, high]"),
    ({"learning": {"agent": "thompson", "action_space": "continuous"}},
     "learning.agent, learning.action_space: agent 'thompson' needs learning.action_space = 'discrete'"),
    ({"learning": {"agent": "random", "observation": "both", "action_space": "continuous"}},
     "learning.observation, learning.action_space: observation 'both' needs the trigger force"),
    ({"learning": {"agent": "random", "prior": "p.json"}}, "learning.agent, learning.prior: agent 'random' cannot"),
    ({"learning": {"agent": "paper", "prior": "p.json", "action_space": "continuous"}},
     "learning.prior, learning.action_space: a population prior needs the discrete action space"),
    ({"teaching": {"touch_min_n": 16.0}},
     "teaching.touch_min_n, teaching.light_max_n: the force bands must not overlap"),
    ({"teaching": {"light_max_n": 20.5}}, "teaching.light_max_n, teaching.deep_min_n: "),
    ({"teaching": {"deep_min_n": 45.0}}, "teaching.deep_min_n, teaching.safe_limit_n: "),
    ({"teaching": {"levels": [20.0, 20.0, 70.0]}}, "teaching.levels: 3 increasing pain values"),
    ({"teaching": {"levels": [20.0, 70.0]}}, "teaching.levels: [20.0, 70.0] has 2 items; allowed 3 items"),
    ({"teaching": {"abdomen": {"head_edge": "+y", "patient_right": "-y"}}},
     "teaching.abdomen.head_edge, teaching.abdomen.patient_right: head_edge '+y' and patient_right '-y' must be "
     "perpendicular"),
    ({"teaching": {"abdomen": {"column_edges": [0.7, 0.3]}}}, "teaching.abdomen.column_edges: two increasing"),
    ({"teaching": {"abdomen": {"row_edges": [0.0, 0.5]}}}, "teaching.abdomen.row_edges[0]: 0.0 is out of range"),
    ({"teaching": {"abdomen": {"centre_mm": [40.0, 0.0]}}},
     "teaching.abdomen.centre_mm, teaching.abdomen.width_mm, teaching.abdomen.length_mm, plate.plate_size_mm: "
     "the phantom reaches +40 +- 100 mm along x, off the 250 mm plate"),
    ({"teaching": {"abdomen": {"length_mm": 260.0}}}, "the phantom reaches +0 +- 130 mm along y"),
    ({"plate": {"plate_size_mm": 180.0}}, "off the 180 mm plate"),
    ({"learning": {"action_space": "continuous", "agent": "random"}, "audio": {"continuous_slots": 0}},
     "learning.action_space, audio.continuous_slots: continuous actions are rendered on demand"),
    ({"learning": {"pitches": [0.8, 1.0]}, "audio": {"continuous_slots": 0}},  # 1.0: also the practice sound
     "learning.pitches, session.familiarisation_pitch, audio.pitches, audio.continuous_slots: [0.8, 1.0] not "
     "rendered in advance"),
    ({"session": {"familiarisation_amplitude": 0.5}, "audio": {"continuous_slots": 0}},
     "session.familiarisation_amplitude, audio.amplitudes, audio.continuous_slots: [0.5] not rendered in advance"),
    ({"acquisition": {"nidaq": {"channels": ["ai1", "ai2"]}}},
     "acquisition.nidaq.channels: ['ai1', 'ai2'] has 2 items"),
]


@pytest.mark.parametrize("values, message", RULES)
def test_each_rule_relating_keys_is_refused_by_the_loader(values, message):
    with pytest.raises(ConfigError) as e:
        config_from_dict(values)
    assert message in str(e.value)


@pytest.mark.parametrize("values", [
    {"learning": {"stop_window": 5, "stop_min_agree": 5}},
    {"teaching": {"light_max_n": 20.0}},  # light up to where deep begins: no intermediate band
    {"teaching": {"abdomen": {"centre_mm": [25.0, -25.0]}}},  # 200 mm phantom, 250 mm plate: 25 mm to spare
    {"teaching": {"abdomen": {"head_edge": "+x", "patient_right": "+y", "width_mm": 120.0, "length_mm": 240.0}}},
    {"learning": {"pitches": [0.7, 1.3]}, "session": {"familiarisation_pitch": 1.1},
     "audio": {"continuous_slots": 0}},  # the session plays only sounds rendered in advance
    {"learning": {"action_space": "continuous", "agent": "random"}},
])
def test_combinations_within_the_rules_load(values):
    config_from_dict(values)


def test_a_rotated_phantom_is_measured_along_the_plate_axes():
    # Head toward +x: the phantom's length lies along x, so 240 mm fits across but not 260 mm.
    turned = {"head_edge": "+x", "patient_right": "+y", "width_mm": 120.0}
    config_from_dict({"teaching": {"abdomen": {**turned, "length_mm": 240.0}}})
    with pytest.raises(ConfigError, match="along x"):
        config_from_dict({"teaching": {"abdomen": {**turned, "length_mm": 260.0}}})


def test_sections_are_frozen_and_changed_copies_are_checked():
    config = Config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.learning.stop_window = 3  # type: ignore[misc]  # the point: mypy refuses it too
    changed = dataclasses.replace(config, learning=dataclasses.replace(config.learning, stop_window=3))
    assert config.learning.stop_window == 10 and changed.learning.stop_window == 3
    with pytest.raises(ConfigError, match="learning.stop_min_agree, learning.stop_window"):
        check_config(changed)


def test_shipped_configurations_keep_every_rule():
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    for path in (root / "packaging" / "robopatient.toml", root / "deploy" / "teaching-kiosk.toml"):
        check_config(load_config(path))

import pytest

from robopatient.config import Config, ConfigError, load_config


def test_defaults_are_the_study_numbers():
    c = Config()
    assert c.signal.moving_average_s == 0.020
    assert c.signal.dead_band_n == 0.5 and c.signal.floor_n == 1.0
    assert c.session.targets_n == [5.0, 10.0, 15.0, 20.0]
    assert c.acquisition.nidaq.scale_n_per_v == [4.019e4, 4.137e4, 4.080e4, 4.049e4]


def test_file_overrides_a_subset(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[signal]\nmoving_average_s = 0.05\n[acquisition.emulator]\nrate_hz = 1000\n")
    c = load_config(p)
    assert c.signal.moving_average_s == 0.05
    assert c.acquisition.emulator.rate_hz == 1000.0
    assert c.signal.floor_n == 1.0


@pytest.mark.parametrize("text, fragment", [
    ("[signal]\nwindow = 3\n", "signal.window: unknown key; allowed keys: tare_s"),
    ("[acquisition]\nsource = 'usb'\n", "acquisition.source: 'usb' is not allowed; expected one of 'serial'"),
    ("[signal]\nfloor_n = 'low'\n", "signal.floor_n: expected float"),
    ("[signal\n", "not valid TOML"),
])
def test_invalid_file_names_the_key(tmp_path, text, fragment):
    p = tmp_path / "c.toml"
    p.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert fragment in str(e.value)
    assert str(p) in str(e.value)


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_config(tmp_path / "nope.toml")


# --------------------------------------------------------------------------- self-describing fields

import dataclasses  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tomllib  # noqa: E402
import typing  # noqa: E402

from robopatient.cli_config import describe_lines  # noqa: E402
from robopatient.config import check_config, config_to_dict  # noqa: E402

BAD_VALUES = [  # (section, key, value as TOML, the key and range the message must name)
    ("acquisition.emulator", "rate_hz", "0",
     "acquisition.emulator.rate_hz: 0.0 is out of range; allowed >= 10.0 and <= 1000.0"),
    ("acquisition.emulator", "rate_hz", "-80",
     "acquisition.emulator.rate_hz: -80.0 is out of range; allowed >= 10.0 and <= 1000.0"),
    ("acquisition.emulator", "rate_hz", "nan", "acquisition.emulator.rate_hz: nan is not a finite number"),
    ("signal", "moving_average_s", "-1", "signal.moving_average_s: -1.0 is out of range; allowed >= 0.0 and <= 1.0"),
    ("signal", "dead_band_n", "-5", "signal.dead_band_n: -5.0 is out of range; allowed >= 0.0 and <= 50.0"),
]


def _leaves(section, prefix=""):
    """(key, field, value) of every leaf setting below a config dataclass instance."""
    hints = typing.get_type_hints(type(section))
    for f in dataclasses.fields(section):
        value, key = getattr(section, f.name), f"{prefix}{f.name}"
        if dataclasses.is_dataclass(hints[f.name]):
            yield from _leaves(value, key + ".")
        else:
            yield key, f, hints[f.name], value


@pytest.mark.parametrize("table, key, value, message", BAD_VALUES)
def test_out_of_range_and_non_finite_numbers_are_refused_naming_key_and_range(tmp_path, table, key, value, message):
    p = tmp_path / "bad.toml"
    p.write_text(f"[{table}]\n{key} = {value}\n")
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert message in str(e.value) and str(p) in str(e.value)


@pytest.mark.parametrize("command", [["monitor", "--source", "emulator", "--duration", "0.1"], ["emulate"], ["config"]])
@pytest.mark.parametrize("table, key, value, message", BAD_VALUES)
def test_a_command_exits_2_with_the_message(tmp_path, command, table, key, value, message):
    p = tmp_path / "bad.toml"
    p.write_text(f"[{table}]\n{key} = {value}\n")
    out = subprocess.run([sys.executable, "-m", "robopatient", *command, "--config", str(p)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stderr
    assert message in out.stderr and "Traceback" not in out.stderr


def test_every_setting_carries_its_meaning_and_its_default_is_allowed():
    leaves = list(_leaves(Config()))
    assert len(leaves) > 150
    check_config(Config())
    for key, f, tp, value in leaves:
        assert f.metadata.get("help"), f"{key} has no meaning (declare it with setting(help=...))"
        if typing.get_origin(tp) is typing.Literal:
            assert value in typing.get_args(tp), key


def test_show_lists_every_key_as_toml_that_loads_back_to_the_defaults():
    text = "\n".join(describe_lines(Config()))
    assert tomllib.loads(text) == config_to_dict(Config())
    for key, f, _, _ in _leaves(Config()):
        name = key.rsplit(".", 1)[-1]
        assert any(line.startswith(f"{name} = ") and f.metadata["help"] in line for line in text.splitlines()), key
    assert ("rate_hz = 80.0  # sample rate of the emulated board (HX711 with RATE high) [Hz] "
            "(float; >= 10.0 and <= 1000.0)") in text
    assert "[learning.interactive]" in text and "lr = 0.03" in text  # a preset's own defaults
    assert 'source = "emulator"' in text and "one of 'serial', 'nidaq', 'emulator', 'replay'" in text


def test_show_command_prints_the_values_of_a_file(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[signal]\ndead_band_n = 0.25\n")
    out = subprocess.run([sys.executable, "-m", "robopatient", "config", "--show", "--config", str(p)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert tomllib.loads(out.stdout)["signal"]["dead_band_n"] == 0.25


@pytest.mark.parametrize("values, fragment", [
    ({"session": {"voices": ["male", "male"]}}, "session.voices: ['male', 'male'] repeats an item"),
    ({"plate": {"cell_positions_mm": [[0.0, 0.0]]}},
     "plate.cell_positions_mm: [[0.0, 0.0]] has 1 items; allowed 4 items"),
    ({"face": {"crop": [1, 2, 3]}}, "face.crop: [1, 2, 3] has 3 items; allowed 0 or 4 items"),
    ({"learning": {"paper": {"clip": 1.0}}}, "learning.paper.clip: 1.0 is out of range; allowed > 0.0 and < 1.0"),
    ({"learning": {"hidden": [64]}}, "learning.hidden: unknown key"),
    ({"learning": {"paper": {"hidden": [64, 0]}}}, "learning.paper.hidden[1]: 0 is out of range; allowed >= 1"),
    ({"session": {"answer_keys": {"1": "yes"}}}, "session.answer_keys.1: 'yes' is not allowed"),
    ({"audio": {"latency": "0.01"}}, "audio.latency: '0.01' is not allowed; expected one of 'low', 'high' or float"),
])
def test_lengths_items_and_choices_are_checked(values, fragment):
    from robopatient.config import config_from_dict
    with pytest.raises(ConfigError) as e:
        config_from_dict(values)
    assert fragment in str(e.value)


def test_a_preset_table_overrides_only_its_keys():
    from robopatient.config import config_from_dict
    c = config_from_dict({"learning": {"interactive": {"epochs": 3}}}).learning
    assert c.interactive.epochs == 3 and c.interactive.lr == 0.03 and c.interactive.policy == "factored"
    assert c.paper == Config().learning.paper


def test_a_configuration_changed_in_code_is_checked_before_a_session():
    from robopatient.session.create import new_session
    config = Config()
    config = dataclasses.replace(config, session=dataclasses.replace(config.session, tracks=0))  # no pair to schedule
    with pytest.raises(ConfigError, match="session.tracks: 0 is out of range; allowed >= 1"):
        check_config(config)
    with pytest.raises(ConfigError, match="session.tracks"):
        new_session(config, None, "P1")

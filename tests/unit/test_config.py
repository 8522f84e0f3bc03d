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

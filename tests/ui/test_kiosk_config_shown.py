"""The operator console names the configuration file the kiosk was started with (not "defaults")."""

from __future__ import annotations

from robopatient.cli import main


def test_the_console_shows_the_config_file_it_was_started_with(qapp, tmp_path, monkeypatch):
    from robopatient.ui.study.controller import KioskController
    cfg = tmp_path / "lab.toml"
    cfg.write_text("[session]\ntrials_per_voice = 12\n")
    seen: dict[str, str] = {}
    dispose = KioskController.dispose

    def spy(self):
        seen["config"] = self.operator.config_path.text()
        dispose(self)
    monkeypatch.setattr(KioskController, "dispose", spy)
    code = main(["kiosk", "--config", str(cfg), "--source", "emulator", "--windowed", "--data-dir",
                 str(tmp_path / "data"), "--exit-after", "0.5"])
    assert code == 0 and seen["config"] == str(cfg.resolve())

"""`robopatient bench voices --plot`: one sheet, the banks side by side on the same scales, labelled."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import soundfile as sf
from PIL import Image

from robopatient.audio import synth
from robopatient.audio.bank import load_bank
from robopatient.audio.cli_bench_voices import SHEET_MAX_HZ, voices_sheet
from robopatient.cli import main


def study_like_bank(folder: Path) -> Path:
    """A bank in the reference study's layout (painsound<voice><n>.wav), 1.5 s long calls: longer
    than any default voice, so a shared time axis shows."""
    folder.mkdir()
    for voice in ("female", "male"):  # the study's files list female first
        calls = [c for c in synth.DEFAULT_CALLS if c.voice == voice][:2]
        for n, call in enumerate(calls, 1):
            x = synth.synthesise(dataclasses.replace(call, duration_s=1.5))
            sf.write(folder / f"painsound{voice}{n}.wav", np.concatenate([x, np.zeros(24_000)]) * 0.3, 48_000)
    return folder


def test_the_sheet_holds_both_banks_on_one_scale(tmp_path):
    default, study = load_bank(), load_bank(study_like_bank(tmp_path / "study"))
    fig = voices_sheet([("default voices", default), ("study recordings", study)])
    headings = [sub._suptitle.get_text() for sub in fig.subfigs if sub._suptitle is not None]
    assert headings == ["default voices", "study recordings"]
    panels = [ax for ax in fig.get_axes() if ax.get_visible() and ax.collections and ax.get_title()]
    n_default = sum(len(ts) for ts in default.voices.values())
    assert len(panels) == n_default + 4
    titles = {ax.get_title() for ax in panels}
    assert {t.name for ts in study.voices.values() for t in ts} <= {t.split(": ", 1)[1] for t in titles}
    # one scale: every panel the same time and frequency range, every image the same colour range
    longest = max(t.duration_s for b in (default, study) for ts in b.voices.values() for t in ts)
    assert {ax.get_xlim() for ax in panels} == {(0.0, longest)} and longest >= 1.5
    assert {ax.get_ylim() for ax in panels} == {(0.0, SHEET_MAX_HZ)}
    assert len({(ax.collections[0].norm.vmin, ax.collections[0].norm.vmax) for ax in panels}) == 1
    # rows are voices in one order for both banks (the study's files list female first)
    first_column = [ax.get_ylabel() for ax in panels if ax.get_ylabel()]
    assert first_column == ["male: frequency (Hz)", "female: frequency (Hz)"] * 2
    assert {ax.get_xlabel() for ax in panels} == {"time (s)", ""}
    assert any(ax.get_xlabel() == "time (s)" for ax in panels)
    colour_bars = [ax for ax in fig.get_axes() if "dB" in ax.get_ylabel()]
    assert len(colour_bars) == 1 and "Hz" in colour_bars[0].get_ylabel()


def test_the_command_writes_one_sheet(tmp_path, capsys):
    bank = study_like_bank(tmp_path / "study")
    code = main(["bench", "voices", str(bank), "--no-modes", "--json",
                 "--plot", str(tmp_path / "plots")])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["plots"] == [str(tmp_path / "plots" / "voices.png")]
    with Image.open(result["plots"][0]) as img:
        img.verify()
    with Image.open(result["plots"][0]) as img:
        assert img.format == "PNG" and img.width > 500 and img.height > 300
        colours = np.unique(np.asarray(img.convert("RGB")).reshape(-1, 3), axis=0)
        assert len(colours) > 200  # spectrograms, not a blank page

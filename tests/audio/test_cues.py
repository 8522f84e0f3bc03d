"""Protocol cues."""

from __future__ import annotations

import numpy as np
import pytest

from robopatient.audio.cues import CUE_PEAK, CUES, render_cue, render_cues


def test_every_cue_renders_clean():
    cues = render_cues(48_000)
    assert set(cues) >= {"palpation_start", "break_start", "break_end"}
    for name, x in cues.items():
        assert x.dtype == np.float32 and 0.1 < len(x) / 48_000 < 2.0, name
        assert np.max(np.abs(x)) == pytest.approx(CUE_PEAK, rel=0.01), name
        assert abs(x[0]) < 0.01 and abs(x[-1]) < 0.01, name  # ramps: no click
        assert np.abs(np.diff(x)).max() < 0.05, name


def test_cue_tones_have_their_pitch():
    x = render_cue("palpation_start", 48_000)
    spec = np.abs(np.fft.rfft(x))
    assert np.argmax(spec) * 48_000 / len(x) == pytest.approx(CUES["palpation_start"][0][0], rel=0.01)


def test_break_start_falls_and_break_end_rises():
    assert [f for f, _ in CUES["break_start"]] == sorted((f for f, _ in CUES["break_start"]), reverse=True)
    assert [f for f, _ in CUES["break_end"]] == sorted(f for f, _ in CUES["break_end"])


def test_unknown_cue():
    with pytest.raises(KeyError, match="unknown cue 'bell'; cues: palpation_start"):
        render_cue("bell", 48_000)

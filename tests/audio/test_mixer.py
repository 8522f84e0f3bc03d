"""The callback's mixer, offline: cut, mix, cues, headroom, slot stealing."""

from __future__ import annotations

import numpy as np
import pytest

from robopatient.audio.mixer import CUE, KNEE, VOICE, Mixer, soft_knee

FADE = 240


def _sine(n: int, freq: float = 200.0, amp: float = 0.45, rate: int = 48_000) -> np.ndarray:
    return (amp * np.sin(2 * np.pi * freq * np.arange(n) / rate)).astype(np.float32)


def _run(mixer: Mixer, frames: int, block: int = 256) -> np.ndarray:
    out = np.zeros(frames, np.float32)
    for i in range(0, frames, block):
        mixer.render(out[i:i + block])
    return out


def test_plays_a_source_exactly_then_silence():
    src = _sine(1000)
    m = Mixer(FADE)
    m.start(src, VOICE, cut=True)
    out = _run(m, 1536)
    assert np.array_equal(out[:1000], src)
    assert not out[1000:].any() and m.active() == 0


def test_cut_fades_the_old_voice_without_a_click():
    a, b = _sine(48_000, 200.0), _sine(4800, 330.0)
    m = Mixer(FADE)
    m.start(a, VOICE, cut=True)
    before = _run(m, 2048 + 64)  # the cut lands where a is far from zero
    assert abs(a[2048 + 64]) > 0.3
    m.start(b, VOICE, cut=True)
    after = _run(m, 4800)
    out = np.concatenate([before, after])
    jumps = np.abs(np.diff(out))
    natural = max(np.abs(np.diff(a)).max(), np.abs(np.diff(b)).max())
    assert jumps.max() <= natural + 0.01
    # after the fade only b is left, exactly
    assert np.array_equal(after[FADE:4800], b[FADE:4800])


def test_a_hard_cut_would_click():
    """The click bound of the test above can fail: without the fade the step is |a[d]|."""
    a = _sine(48_000, 200.0)
    m = Mixer(1)  # a one-frame fade is a hard cut
    m.start(a, VOICE, cut=True)
    before = _run(m, 2048 + 64)
    m.start(_sine(4800, 330.0), VOICE, cut=True)
    out = np.concatenate([before, _run(m, 512)])
    assert np.abs(np.diff(out)).max() > np.abs(np.diff(a)).max() + 0.1


def test_mix_overlays_and_a_cue_never_cuts_a_voice():
    a, b, c = _sine(3000, 200.0, 0.3), _sine(3000, 300.0, 0.3), _sine(1000, 880.0, 0.25)
    m = Mixer(FADE)
    m.start(a, VOICE, cut=False)
    first = _run(m, 512)
    m.start(b, VOICE, cut=False)
    m.start(c, CUE, cut=True)
    second = _run(m, 2048)
    assert np.allclose(first, a[:512])
    expected = a[512:2560] + b[:2048]
    expected[:1000] += c
    assert np.allclose(second, expected, atol=1e-6)


def test_new_cue_cuts_the_old_cue_only():
    voice, cue1, cue2 = _sine(4000, 200.0, 0.3), _sine(4000, 880.0, 0.2), _sine(500, 440.0, 0.2)
    m = Mixer(FADE)
    m.start(voice, VOICE, cut=True)
    m.start(cue1, CUE, cut=True)
    _run(m, 256)
    m.start(cue2, CUE, cut=True)
    out = _run(m, 1024)
    # after the fade: voice + cue2 only
    assert np.allclose(out[FADE:500], voice[256 + FADE:756] + cue2[FADE:500], atol=1e-6)


def test_overlaps_never_clip():
    loud = np.full(2000, 0.5, np.float32)
    m = Mixer(FADE)
    for _ in range(4):  # four voices at -6 dBFS: 2.0 summed
        m.start(loud, VOICE, cut=False)
    m.start(np.full(2000, 0.25, np.float32), CUE, cut=True)
    out = _run(m, 2000)
    assert np.max(np.abs(out)) < 1.0
    assert np.max(np.abs(out)) > KNEE  # loud, but not clipped


def test_soft_knee_is_identity_below_the_knee_and_bounded_above():
    x = np.linspace(-3, 3, 6001).astype(np.float32)
    y = soft_knee(x.copy())
    below = np.abs(x) <= KNEE
    assert np.array_equal(y[below], x[below])
    assert np.all(np.abs(y) < 1.0) and np.all(np.diff(y) >= 0)  # monotonic, no wrap


def test_burst_steals_the_slot_closest_to_its_end():
    m = Mixer(FADE, slots=2)
    long, short = np.full(10_000, 0.1, np.float32), np.full(300, 0.2, np.float32)
    m.start(long, VOICE, cut=False)
    m.start(short, VOICE, cut=False)
    newest = np.full(5000, 0.05, np.float32)
    m.start(newest, VOICE, cut=False)  # no free slot: the short one is dropped
    out = _run(m, 256)
    assert np.allclose(out, 0.15) and m.active() == 2


def test_fade_out_all():
    m = Mixer(FADE)
    m.start(_sine(48_000), VOICE, cut=True)
    m.start(_sine(48_000, 880.0, 0.2), CUE, cut=True)
    _run(m, 256)
    m.fade_out()
    out = _run(m, 1024)
    assert not out[FADE:].any() and m.active() == 0


@pytest.mark.parametrize("frames", [1, 255, 4096, 10_000])
def test_any_block_size(frames):
    src = _sine(20_000)
    m = Mixer(FADE, max_frames=512)
    m.start(src, VOICE, cut=True)
    out = np.zeros(frames, np.float32)
    m.render(out)
    assert np.array_equal(out, src[:frames])

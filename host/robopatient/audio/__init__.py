"""Pain sounds: voice banks, variant rendering, a low-latency player and the protocol cues.

Interface for the session engine::

    from robopatient.audio import open_player, AudioDeviceError

    player = open_player(config.audio)          # renders every variant of every voice, opens
                                                # the output (backend "sounddevice" or "none")
    player.set_voice("male")                    # O(1): variants were rendered at start
    vid = player.variant_id(track, amplitude_index, pitch_index)     # the discrete action
    vid = player.prepare(track, amplitude, pitch)   # any values (continuous actions): renders
                                                    # off-grid values now; call before the trial
    tr = player.trigger(vid)                    # from any thread (acquisition): O(1), no
                                                # rendering, no buffer allocation
    onset = tr.onset_monotonic(timeout=1.0)     # time.monotonic() of the first sample's output
                                                # (callback timing info); None if not started
    player.play_cue("palpation_start")          # cues.CUES: palpation_start, break_start,
                                                # break_end, voice_break_start, session_end
    player.stop()                               # fade out everything
    player.close()

- `open_player(config: AudioConfig | None = None, bank: VoiceBank | str | Path | None = None)
  -> Player`: bank None uses `config.bank`, empty = the default voices (`default_bank_path()`,
  ``sounds/`` of the repository or of a PyInstaller bundle). A bank folder has a ``bank.toml``
  manifest or the study's layout (``painsoundmale1.wav`` ...); see `bank`.
- No output device, or `config.device` not found: `AudioDeviceError`, whose message lists the
  devices PortAudio found and suggests backend ``none`` (a silent player with the same timing).
- Variant ids: ``track * (n_amp * n_pitch) + amplitude_index * n_pitch + pitch_index`` over
  `config.amplitudes` x `config.pitches` (the study's 4 x 4), for the current voice; ids from
  ``grid.size`` on are continuous slots filled by `prepare`. `player.key(vid)` -> `VariantKey`
  (track, amplitude, pitch) for the log; `player.variant(vid)` -> the rendered samples.
- `Trigger`: ``t_trigger`` (monotonic time of the call), ``onset_monotonic(timeout)``,
  ``onset_frame`` (frame of the output stream), ``duration_s``, ``key``, ``dropped``. Trigger
  objects come from a ring of `Player.QUEUE` (256) and are reused after 256 further triggers.
- Retrigger while a voice plays (`config.retrigger`): ``"cut"`` fades the old voice out over
  `config.fade_ms` (5 ms) while the new one starts; ``"mix"`` overlays them. Cues have their
  own bus and never cut a voice. The mix never clips (headroom plus a soft knee; see `mixer`).
- Pitch (`config.pitch_mode`): ``"resample"`` as the reference (pitch and duration change
  together) or ``"preserve-duration"``; see `variants`.

Modules: bank (voice banks and loaders), variants (rendering), mixer (the callback's mixing),
player (backends, triggers), cues, synth (the default voices' acoustic model), loopback (JACK
dummy server and loopback recorder for tests and the benchmark), bench (`robopatient bench audio`).
"""

from robopatient.audio.bank import BankError, Track, VoiceBank, default_bank_path, load_bank
from robopatient.audio.cues import CUES
from robopatient.audio.player import AudioDeviceError, Player, SilentPlayer, StreamPlayer, Trigger, open_player
from robopatient.audio.variants import VariantGrid, VariantKey

__all__ = ["AudioDeviceError", "BankError", "CUES", "Player", "SilentPlayer", "StreamPlayer",
           "Track", "Trigger", "VariantGrid", "VariantKey", "VoiceBank", "default_bank_path",
           "load_bank", "open_player"]

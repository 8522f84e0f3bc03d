"""`robopatient bench audio`: trigger-to-output latency through a JACK loopback, render time.

Starts a private JACK server on the dummy driver (48 kHz, 256-frame periods unless told
otherwise), opens the real player on it, records its output port with a second JACK client and
triggers random variants at random moments (each after silence, so the first sample is found
exactly: the mixer's silence is exact zeros).

Reported (milliseconds unless named otherwise):
- trigger_to_output_ms_median / _p90: trigger() call -> the variant's first sample arriving at
  the loopback recorder's input (measured; the JACK cycle's start time + the sample's offset);
- trigger_to_dac_ms_median / _p90: trigger() call -> the onset the player reports for the log
  (the callback's DAC time: the loopback time + the driver's playback latency);
- onset_vs_loopback_ms_median: reported onset - measured loopback time (= that playback latency);
- stream_latency_ms: the output latency PortAudio reports for the stream;
- render_all_s: rendering every variant of every voice (and the cues) at start;
- glitched: triggers left out because the recorded onset did not match the variant (an xrun of
  a loaded machine mangled the block); underflows: callbacks PortAudio flagged as late.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from typing import Any

import numpy as np

from robopatient import files
from robopatient.audio.bank import load_bank
from robopatient.audio.loopback import (
    JackServer,
    JackUnavailable,
    LoopbackRecorder,
    first_sound,
    leading_zeros,
    release_portaudio,
    use_server,
)
from robopatient.audio.player import StreamPlayer
from robopatient.config import AudioConfig
from robopatient.verdicts import Target, attach, exit_status, judge, lines

MATCH_S = 0.02  # compare this much of each recorded onset with the rendered variant


JUDGED = [
    Target("trigger_to_output_ms_median", "<=", 20.0, "ms",
           "judgement call: the sound follows the force crossing as closely as the face does (a 60 Hz screen "
           "shows it 17-33 ms later); the original checked once per 200-sample block, up to 200 ms late"),
    Target("underflows", "==", 0, "", "a late callback is a click or a gap the participant hears"),
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--triggers", type=int, default=40, help="number of triggers (default 40)")
    parser.add_argument("--jack-server", default="",
                        help="use this running JACK server instead of starting a private one")
    parser.add_argument("--rate", type=int, default=48_000, help="JACK sample rate")
    parser.add_argument("--period", type=int, default=256, help="JACK frames per period")
    parser.add_argument("--sync", action="store_true",
                        help="start jackd in synchronous mode (-S: one period less output latency)")
    parser.add_argument("--bank", default="", help="voice bank folder (default: the default voices)")
    parser.add_argument("--pitch-mode", choices=("resample", "preserve-duration", "preserve-formants"),
                        default="resample", help="how pitch factors are rendered")
    parser.add_argument("--seed", type=int, default=0, help="seed of the variants triggered")


def measure(server: str, config: AudioConfig, bank_path: str, triggers: int, seed: int) -> dict[str, Any]:
    use_server(server)
    rng = random.Random(seed)
    bank = load_bank(bank_path or None)
    player = StreamPlayer(config, bank)
    recorder = LoopbackRecorder(server, seconds=triggers * 0.3 + 5.0)
    try:
        recorder.connect()
        time.sleep(0.2)
        recorder.start()
        shots = []
        for _ in range(triggers):
            time.sleep(rng.uniform(0.04, 0.1))  # a random phase against the audio cycle
            vid = rng.randrange(player.grid.size)
            tr = player.trigger(vid)
            onset = tr.onset_monotonic(2.0)
            time.sleep(0.03)
            player.stop()
            time.sleep(0.02)  # the 5 ms fade ends in exact silence before the next trigger
            shots.append((vid, tr.t_trigger, onset))
        time.sleep(0.1)
        rec = recorder.stop()
        fs, block = recorder.samplerate, recorder.blocksize
        starts = recorder.cycle_start[: recorder.frames // block]
        loop_ms, dac_ms, diff_ms, glitched = [], [], [], 0
        for vid, t_trigger, onset in shots:
            ref = player.variant(vid)
            first_block = max(0, int(np.searchsorted(starts, t_trigger)) - 2)
            found = first_sound(rec, first_block * block)
            if found is None or onset is None:
                glitched += 1
                continue
            at = found - leading_zeros(ref)
            n = int(MATCH_S * fs)
            seg = rec[at:at + n]
            if len(seg) < n or np.corrcoef(seg, ref[:n])[0, 1] < 0.99:
                glitched += 1  # an xrun of this loaded machine mangled the block: not a latency sample
                continue
            loop = recorder.time_of(at)
            loop_ms.append((loop - t_trigger) * 1e3)
            dac_ms.append((onset - t_trigger) * 1e3)
            diff_ms.append((onset - loop) * 1e3)
        underflows = player.underflows
        stream_latency = player.latency_s
    finally:
        recorder.close()
        player.close()
    if not loop_ms:
        raise RuntimeError("no trigger could be measured through the loopback")
    return {
        "trigger_to_output_ms_median": round(float(np.median(loop_ms)), 3),
        "trigger_to_output_ms_p90": round(float(np.percentile(loop_ms, 90)), 3),
        "trigger_to_dac_ms_median": round(float(np.median(dac_ms)), 3),
        "trigger_to_dac_ms_p90": round(float(np.percentile(dac_ms, 90)), 3),
        "onset_vs_loopback_ms_median": round(float(np.median(diff_ms)), 3),
        "stream_latency_ms": round(stream_latency * 1e3, 3),
        "render_all_s": round(player.render_s, 4),
        "variants_rendered": sum(g.size for g in player.grids.values()),
        "triggers": triggers,
        "measured": len(loop_ms),
        "glitched": glitched,
        "underflows": underflows,
        "samplerate": config.samplerate,
        "blocksize": config.blocksize,
        "pitch_mode": config.pitch_mode,
    }


def run(args: argparse.Namespace) -> int:
    config = AudioConfig(samplerate=args.rate, blocksize=args.period, pitch_mode=args.pitch_mode)
    server = None
    try:
        if args.jack_server:
            name = args.jack_server
        else:
            server = JackServer(rate=args.rate, period=args.period, sync=args.sync).start()
            name = server.name
        result = measure(name, config, args.bank, args.triggers, args.seed)
    except JackUnavailable as exc:
        print(f"robopatient bench audio: {exc}", file=sys.stderr)
        return 2
    finally:
        if server is not None:  # ours: PortAudio lets go of it first
            release_portaudio()
            server.stop()
    result["jack"] = (f"dummy {args.rate} Hz, {args.period}-frame periods"
                      + (", synchronous" if args.sync else ""))
    verdicts = judge(result, JUDGED)
    attach(result, verdicts)
    if args.json:
        print(files.to_json(result))
    else:
        for key, value in result.items():
            if key not in ("verdicts", "pass"):
                print(f"{key:30s} {value}")
        print("\n".join(["", *lines(verdicts)]))
    return exit_status(verdicts, args)
    return 0

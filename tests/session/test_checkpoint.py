"""Checkpoints are data only (planted payloads: tests/faults/test_session_folders.py); a damaged
last checkpoint falls back to the previous intact one and its trials are run again."""

from __future__ import annotations

import csv
import io

import pytest

from robopatient import cli
from robopatient.session import checkpoint, logs

CONFIG = """[session]
voices = ["male"]
familiarisation_trials = 0
trials_per_voice = 4
break_after_trial = 0
[learning]
agent = "interactive"
"""
COMPARED = ("seq", "trial", "target_n", "track", "action", "amplitude", "pitch", "answer", "reward")


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ckpt")
    config = tmp / "c.toml"
    config.write_text(CONFIG)
    out = io.StringIO()
    import contextlib
    with contextlib.redirect_stdout(out):
        assert cli.main(["session", "run", "--config", str(config), "--autopilot", "parametric",
                         "--participant", "P1", "--fast", "--quiet", "--out", str(tmp / "o")]) == 0
    return out.getvalue().splitlines()[0].split(" ", 1)[1]


@pytest.fixture
def folder(finished, tmp_path):
    import shutil
    return shutil.copytree(finished, tmp_path / "session")


def rows(folder):
    with open(folder / logs.TRIALS, newline="") as f:
        return [{c: r[c] for c in COMPARED} for r in csv.DictReader(f)]


def last_checkpoint(folder):
    return folder / logs.read_trials(folder).rows[-1]["checkpoint"]


def test_checkpoints_are_data_only_and_round_trip(folder):
    state = checkpoint.load(last_checkpoint(folder))
    assert state["format"] == 2 and set(state["agents"]) == {"male"}
    assert (folder / "checkpoints" / "start.ckpt").is_file()
    assert not list(folder.rglob("*.pkl"))


@pytest.mark.parametrize("damage", ["zeros", "truncated"])
def test_a_damaged_last_checkpoint_falls_back_and_the_trial_is_run_again(folder, capsys, damage):
    original = rows(folder)
    path = last_checkpoint(folder)
    data = path.read_bytes()
    path.write_bytes(bytes(len(data)) if damage == "zeros" else data[: len(data) // 2])
    point = logs.recover(folder)
    assert point.next_position == (3, 1) and len(point.rows) == 3
    assert any(p.endswith("trials-rows.csv") for p in point.discarded)
    assert any(p.endswith("checkpoints-004-1.ckpt") for p in point.discarded)
    moved = next(folder / p for p in point.discarded if p.endswith("trials-rows.csv"))
    assert moved.read_text().count("\n") == 2  # the header and the one row after the intact checkpoint
    logs.FOLDER_LOCK.release(folder)
    assert cli.main(["session", "resume", str(folder), "--quiet"]) == 0
    assert "END end completed=4/4" in capsys.readouterr().out
    assert rows(folder) == original  # the same decisions and answers as before the damage


def test_every_checkpoint_damaged_down_to_the_start_is_an_error(folder):
    for p in (folder / "checkpoints").glob("*.ckpt"):
        p.write_bytes(b"\0" * 64)
    with pytest.raises(logs.SessionLogError, match="start.ckpt: damaged checkpoint"):
        logs.recover(folder)


# ---------------------------------------------------------------- the format itself

def test_plain_data_numpy_and_tagged_values_come_back_as_they_were():
    import numpy as np
    state = {"n": 3, "x": 2.5, "nan": float("nan"), "s": "é", "ok": True, "none": None, "big": 2**80,
             "pair": (1, (2, "b")), "int_keys": {0: {"step": 3}, 1: [None]}, "blob": b"\x00\xff",
             "array": np.arange(6, dtype=np.int16).reshape(2, 3), "scalar": np.float32(0.25),
             "~": "a key that looks like a tag"}
    back = checkpoint.loads(checkpoint.dumps(state))
    assert back.keys() == state.keys() and back["nan"] != back["nan"]
    for key in ("n", "x", "s", "ok", "none", "big", "pair", "int_keys", "blob", "~"):
        assert back[key] == state[key] and type(back[key]) is type(state[key]), key
    assert back["array"].dtype == np.int16 and (back["array"] == state["array"]).all()
    assert type(back["scalar"]) is np.float32 and back["scalar"] == 0.25


@pytest.mark.parametrize("value, where", [
    ({"a": [1, {2: object()}]}, r"state\['a'\]\[1\]\[2\]"),
    ({"a": {1, 2}}, r"builtins.set at state\['a'\]"),
    ({"x": __import__("numpy").array([None, 1], dtype=object)}, r"Python objects at state\['x'\]"),
])
def test_anything_but_data_is_a_type_error_naming_where_it_is(value, where):
    with pytest.raises(TypeError, match=where):
        checkpoint.dumps(value)


def _zip(members):
    import zipfile
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    return buf.getvalue()


def _npz(**arrays):
    import numpy as np
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _object_array_npz():
    import numpy as np
    good = checkpoint.dumps({"m": np.zeros(2)})
    import zipfile
    with zipfile.ZipFile(io.BytesIO(good)) as z:
        members = {n: z.read(n) for n in z.namelist()}
    buf = io.BytesIO()
    np.save(buf, np.array([{"a": 1}], dtype=object), allow_pickle=True)  # a pickled object array
    members["a0.npy"] = buf.getvalue()
    return _zip(members)


def _foreign_structure(doc):
    import json

    import numpy as np
    return _npz(structure=np.frombuffer(json.dumps(doc).encode(), np.uint8))


@pytest.mark.parametrize("data, kind, message", [
    (b"\0" * 300, checkpoint.DAMAGED, "all zero"),
    (checkpoint.dumps({"a": 1, "b": list(range(300))})[:200], checkpoint.DAMAGED, "truncated or corrupt"),
    (b"\x80\x04\x95garbage", checkpoint.REFUSED, "a pickle stream"),
    (_object_array_npz(), checkpoint.REFUSED, "array of Python objects"),
    (_zip({"archive/data.pkl": b"\x80\x02}q\x00.", "archive/version": b"3\n"}), checkpoint.REFUSED,
     r"not a checkpoint of this program \(a zip archive holding archive/data.pkl"),
    (_npz(weights=__import__("numpy").zeros(3)), checkpoint.REFUSED, "not a checkpoint of this program"),
    (_foreign_structure({"format": "robopatient-checkpoint", "version": 1, "root": {"~": "code"}}),
     checkpoint.REFUSED, "unknown entry 'code'"),
    (_foreign_structure({"format": "robopatient-checkpoint", "version": 1, "root": {"~": "ndarray", "member": "a9"}}),
     checkpoint.REFUSED, "names no array"),
    (_foreign_structure({"format": "robopatient-checkpoint", "version": 7, "root": None}),
     checkpoint.REFUSED, "format version 7"),
], ids=["zeros", "truncated", "pickle", "object-array", "torch-zip", "foreign-npz", "unknown-tag",
        "missing-array", "newer-version"])
def test_bad_checkpoint_bytes_are_classified_with_a_clear_message(data, kind, message):
    with pytest.raises(checkpoint.CheckpointError, match=message) as err:
        checkpoint.loads(data, "x.ckpt")
    assert err.value.kind == kind and str(err.value).startswith("x.ckpt: ")


def _bomb(uncompressed: int) -> bytes:
    """A deflated .npy member of `uncompressed` zero bytes (a zip bomb: ~1 MB on disk)."""
    import zipfile

    import numpy as np
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "|u1", "fortran_order": False,
                                                  "shape": (uncompressed,)})
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        with z.open("a0.npy", "w", force_zip64=True) as f:
            f.write(header.getvalue())
            block = bytes(1 << 24)
            for _ in range(uncompressed >> 24):
                f.write(block)
    return buf.getvalue()


def _claims(shape) -> bytes:
    """A well-formed checkpoint whose one array's .npy header claims `shape` (bytes it lacks)."""
    import zipfile

    import numpy as np
    good = checkpoint.dumps({"m": np.zeros(2)})
    with zipfile.ZipFile(io.BytesIO(good)) as z:
        members = {n: z.read(n) for n in z.namelist()}
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": shape})
    members["a0.npy"] = header.getvalue() + bytes(16)
    return _zip(members)


@pytest.mark.parametrize("data, message", [
    (lambda: _bomb(300 << 20), "bytes uncompressed"),
    (lambda: _claims((10 ** 12,)), "its header claims"),
], ids=["zip-bomb", "npy-header-claims-1e12"])
def test_checkpoint_sizes_are_bounded_before_anything_is_decompressed(data, message):
    import tracemalloc
    blob = data()
    tracemalloc.start()
    try:
        with pytest.raises(checkpoint.CheckpointError, match=message) as err:
            checkpoint.loads(blob, "x.ckpt")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert err.value.kind == checkpoint.REFUSED and str(err.value).startswith("x.ckpt: ")
    assert peak < 64 << 20  # refused from the directory and headers, not after decompressing


@pytest.mark.parametrize("data, message", [
    (lambda: _tensor_on_strings(), "wrong type"),
    (lambda: _deep_structure(), "nested too deep"),
], ids=["tensor-tag-on-strings", "deep-structure"])
def test_checkpoint_structure_errors_are_refused_naming_the_file(data, message):
    with pytest.raises(checkpoint.CheckpointError, match=message) as err:
        checkpoint.loads(data(), "x.ckpt")
    assert err.value.kind == checkpoint.REFUSED and str(err.value).startswith("x.ckpt: ")


def _tensor_on_strings() -> bytes:
    import json

    import numpy as np
    doc = {"format": "robopatient-checkpoint", "version": 1,
           "root": {"~": "tensor", "member": "a0", "dtype": "torch.float32"}}
    return _npz(structure=np.frombuffer(json.dumps(doc).encode(), np.uint8), a0=np.array(["abc"]))


def _deep_structure() -> bytes:
    import numpy as np
    text = '{"format": "robopatient-checkpoint", "version": 1, "root": ' + "[" * 100_000 + "]" * 100_000 + "}"
    return _npz(structure=np.frombuffer(text.encode(), np.uint8))


def test_a_ppo_agents_state_round_trips_to_identical_decisions():
    import numpy as np
    import torch

    from robopatient.config import LearningConfig
    from robopatient.learning import build_observation, make_agent
    config = LearningConfig()
    obs = [build_observation(f, f, config) for f in (5.0, 10.0, 15.0, 20.0)]

    def run(agent, n, seed):
        rng, actions = np.random.default_rng(seed), []
        for t in range(n):
            d = agent.act(obs[(t // 10) % 4])
            actions.append(d.action)
            agent.feedback(d, float(rng.random() < (0.9 if d.action == 6 else 0.3)))
        return actions

    straight = make_agent(config, 3, "interactive")
    run(straight, 40, 5)  # updates: the optimiser state now has int keys and 0-d tensors
    state = straight.state_dict()
    assert state["optimizer"]["state"] and all(type(k) is int for k in state["optimizer"]["state"])
    back = checkpoint.loads(checkpoint.dumps(state))
    assert isinstance(back["actor"]["0.weight"], torch.Tensor)
    assert torch.equal(back["generator"], state["generator"]) and back["buffer"] == state["buffer"]
    expected = run(straight, 60, 9)
    resumed = make_agent(config, 999, "interactive")  # another seed: everything comes from the state
    resumed.load_state_dict(back)
    assert run(resumed, 60, 9) == expected


# Creates a real session (default agent: PPO, deferred) and reads its start checkpoint back.
NO_TORCH = r"""
import sys, tempfile
from pathlib import Path
from robopatient.clock import VirtualClock
from robopatient.config import Config
from robopatient.session import checkpoint
from robopatient.session.create import new_session
from robopatient.sources import open_source
config, clock = Config(), VirtualClock()
source = open_source(config, "emulator", clock=clock)
source.start()
engine = new_session(config, source, "P1", data_dir=tempfile.mkdtemp(), clock=clock)
state = checkpoint.load(engine.folder / "checkpoints" / "start.ckpt")
agents = {v: checkpoint.loads(b) for v, b in engine._state((0, 1))["agents"].items()}
print(type(engine.agents[engine.voices[0]]).__name__, state["agents"], agents, "torch" in sys.modules)
"""


def test_creating_a_session_with_a_deferred_agent_does_not_import_torch():
    import subprocess
    import sys
    out = subprocess.run([sys.executable, "-c", NO_TORCH], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split() == ["DeferredAgent", "{'male':", "None,", "'female':", "None}",
                                  "{'male':", "None,", "'female':", "None}", "False"], out.stdout

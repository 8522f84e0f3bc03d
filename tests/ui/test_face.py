"""robopatient.face: action units, intensity, the drawn face and face packs (real QImage renders)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtGui import QColor, QImage, QPainter

from robopatient.config import FaceConfig
from robopatient.face import action_units, follow, frame_index, intensity_from_force, load_face
from robopatient.face.drawn import DrawnFace
from robopatient.face.pack import FacePack, FacePackError, frame_files, resolve_identity


@pytest.fixture(scope="module")
def gui(qapp):
    return qapp


# ------------------------------------------------------------------ pure parts


def test_action_units_rise_with_intensity_and_span_0_to_1():
    grid = [action_units(i) for i in range(0, 101)]
    names = list(grid[0].__dataclass_fields__)
    for name in names:
        values = [getattr(a, name) for a in grid]
        assert values[0] == 0.0 and values[-1] == 1.0, name
        assert all(b >= a for a, b in zip(values, values[1:])), f"{name} is not monotone"
    # The brow moves first, eye closure comes late (the pain expression's order).
    assert action_units(30).brow_lower > action_units(30).eye_closure


def test_intensity_is_five_times_force_clamped():
    assert intensity_from_force(4.0) == 20.0
    assert intensity_from_force(20.0) == 100.0
    assert intensity_from_force(35.0) == 100.0
    assert intensity_from_force(-3.0) == 0.0
    assert intensity_from_force(math.nan) == 0.0
    assert intensity_from_force(10.0, per_n=2.0, max_intensity=50) == 20.0


def test_follow_is_smooth_and_never_overshoots():
    x, xs = 0.0, []
    for _ in range(60):
        x = follow(x, 100.0, 1 / 60, 0.05)
        xs.append(x)
    assert all(b > a for a, b in zip(xs, xs[1:]))
    assert xs[0] < 50 and xs[-1] > 99.9 and max(xs) <= 100.0
    assert follow(10.0, 80.0, 0.016, 0.0) == 80.0  # no smoothing


def test_frame_index_maps_intensity_to_frames():
    assert frame_index(0, 101) == 0 and frame_index(100, 101) == 100 and frame_index(50, 11) == 5
    assert frame_index(150, 101) == 100 and frame_index(-5, 101) == 0


# ------------------------------------------------------------------ drawn face


@pytest.mark.parametrize("style", ["male", "female"])
def test_drawn_face_changes_with_pain_and_is_cached(gui, px, style, screenshots):
    face = DrawnFace(style, 256)
    a0, a100 = px.image_array(face.image(0)), px.image_array(face.image(100))
    opaque = (a0[..., 3] > 0).mean()
    assert 0.3 < opaque < 0.95, "the face fills its square but is not a filled block"
    assert px.changed_fraction(a0, a100) > 0.03, "intensity 0 and 100 look the same"
    assert px.changed_fraction(px.image_array(face.image(50)), a100) > 0.01
    assert face.image(40.2) is face.image(39.9)  # same level -> the cached image
    strip = QImage(256 * 5, 256, QImage.Format_ARGB32_Premultiplied)
    strip.fill(QColor(255, 255, 255))
    p = QPainter(strip)
    for i, level in enumerate((0, 25, 50, 75, 100)):
        p.drawImage(i * 256, 0, face.image(level))
    p.end()
    assert strip.save(str(screenshots / f"face-drawn-{style}.png"))


def test_drawn_faces_differ_between_male_and_female(gui, px):
    m, f = px.image_array(DrawnFace("male", 200).image(0)), px.image_array(DrawnFace("female", 200).image(0))
    assert px.changed_fraction(m, f) > 0.05


def test_drawn_face_rejects_unknown_style(gui):
    with pytest.raises(ValueError, match="unknown drawn face style 'robot'"):
        DrawnFace("robot")


def test_load_face_picks_drawn_style_from_voice(gui):
    assert load_face(FaceConfig(), "female").name == "drawn-female"
    assert load_face(FaceConfig(), "male").name == "drawn-male"
    assert load_face(FaceConfig(drawn_style="female"), "male").name == "drawn-female"


# ------------------------------------------------------------------ face packs


def _write_pack(folder, n=3, size=(40, 30), skip=(), odd=None):
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(n):
        if k in skip:
            continue
        w, h = (odd if k == n - 1 and odd else size)
        img = QImage(w, h, QImage.Format_ARGB32)
        img.fill(QColor(10 * k, 100, 255 - 10 * k))
        assert img.save(str(folder / f"{k}.png"))
    return folder


def test_reference_pack_loads_with_both_identities(gui, px, shared_dir):
    faces = shared_dir / "assets" / "robopatient-ppo" / "faces"
    # "white_female" also ends in "male": the identity must match "_male" exactly.
    assert resolve_identity(faces, "male").name == "white_male"
    assert resolve_identity(faces, "female").name == "white_female"
    pack = load_face(FaceConfig(pack=str(faces)), "male")
    assert pack.levels == 101 and pack.size == (500, 500)
    a0, a100 = px.image_array(pack.image(0)), px.image_array(pack.image(100))
    assert px.changed_fraction(a0, a100) > 0.02
    assert pack.image(50.2) is pack.frame(50)


def test_reference_pack_with_crop_rotation_scale(gui, px, shared_dir):
    faces = shared_dir / "assets" / "robopatient-ppo" / "faces"
    cfg = FaceConfig(pack=str(faces), crop=[50, 0, 400, 300], rotation_deg=-90, scale=0.5)
    pack = load_face(cfg, "female")
    assert pack.size == (150, 200)  # 400 x 300 crop, turned on its side, halved
    assert px.image_array(pack.image(100)).shape[:2] == (200, 150)


def test_pack_in_a_plain_folder_and_explicit_identity(gui, px, tmp_path):
    _write_pack(tmp_path / "plain", 4)
    assert resolve_identity(tmp_path / "plain", "male") == tmp_path / "plain"
    _write_pack(tmp_path / "multi" / "anna", 3)
    _write_pack(tmp_path / "multi" / "bob", 3)
    cfg = FaceConfig(pack=str(tmp_path / "multi"), identities={"female": "anna", "male": "bob"})
    assert load_face(cfg, "female").name == "anna"
    pack = FacePack(tmp_path / "plain")
    assert pack.levels == 4 and pack.level(100) == 3 and pack.level(0) == 0
    assert px.image_array(pack.image(0))[0, 0, 2] == 0 and px.image_array(pack.image(100))[0, 0, 2] == 30


@pytest.mark.parametrize("case, fragment", [
    ("gap", "missing 2.png"),
    ("unreadable", "not a readable PNG"),
    ("size", "differs from frame 0"),
    ("one-frame", "needs frames 0.png..N.png"),
    ("no-folder", "does not exist"),
    ("crop", "is outside the 40 x 30 frames"),
])
def test_bad_packs_are_clear_errors(gui, tmp_path, case, fragment):
    folder = tmp_path / "pack"
    kwargs = {}
    if case == "gap":
        _write_pack(folder, 4, skip=(2,))
    elif case == "unreadable":
        _write_pack(folder, 3)
        (folder / "1.png").write_bytes(b"not a png at all")
    elif case == "size":
        _write_pack(folder, 3, odd=(41, 30))
    elif case == "one-frame":
        _write_pack(folder, 1)
    elif case == "crop":
        _write_pack(folder, 3)
        kwargs["crop"] = [10, 10, 40, 10]
    with pytest.raises(FacePackError, match=fragment):
        pack = FacePack(folder, **kwargs)
        pack.preload()


def test_no_identity_for_voice_names_the_fix(gui, tmp_path):
    _write_pack(tmp_path / "faces" / "alice", 3)
    with pytest.raises(FacePackError, match=r"no identity for voice 'male' \(sub-folders: alice\).*identities"):
        resolve_identity(tmp_path / "faces", "male")
    with pytest.raises(FacePackError, match="identity 'carol' for voice 'male' does not exist"):
        resolve_identity(tmp_path / "faces", "male", {"male": "carol"})


def test_frame_files_orders_numerically(tmp_path, gui):
    _write_pack(tmp_path / "p", 12)
    assert [p.name for p in frame_files(tmp_path / "p")][:3] == ["0.png", "1.png", "2.png"]
    assert frame_files(tmp_path / "p")[-1].name == "11.png"
    assert np.all(np.diff([int(p.stem) for p in frame_files(tmp_path / "p")]) == 1)

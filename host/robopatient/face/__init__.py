"""Pain faces: face packs (folders of PNG frames) and the built-in face drawn with QPainter.

    face = load_face(config.face, voice="male", size_px=512)   # Face: a FacePack or a DrawnFace
    img = face.image(intensity)                                 # QImage for intensity 0..100
    face.levels, face.size, face.name, face.preload()           # preload() is safe in a worker thread

    intensity_from_force(force_n, per_n=5.0, max_intensity=100)   # PI = 5 x F, clamped
    follow(current, target, dt_s, tau_s)                          # smooth display-rate follower
    action_units(intensity) -> ActionUnits                        # the pain AUs (pure, no Qt)

Uses QtGui only (QImage, QPainter): no widgets, so it also runs with a QGuiApplication.
"""

from __future__ import annotations

from typing import Protocol

from robopatient.config import FaceConfig
from robopatient.face.units import ActionUnits, action_units, follow, frame_index, intensity_from_force


class Face(Protocol):
    name: str
    levels: int  # distinct frames, neutral .. full pain

    @property
    def size(self) -> tuple[int, int]: ...
    def image(self, intensity: float): ...  # QImage
    def frame(self, index: int): ...  # QImage
    def level(self, intensity: float) -> int: ...
    def preload(self) -> None: ...


def drawn_style(config: FaceConfig, voice: str) -> str:
    if config.drawn_style != "auto":
        return config.drawn_style
    return "female" if voice.lower().startswith("f") else "male"


def load_face(config: FaceConfig, voice: str, size_px: int = 512) -> Face:
    """The face for `voice`: the configured pack's identity, or the drawn face (pack empty).

    `size_px` is the side of the drawn face; a pack keeps its frames' own size (after crop,
    rotation and scale). Raises FacePackError for an unusable pack.
    """
    if not config.pack:
        from robopatient.face.drawn import DrawnFace
        return DrawnFace(drawn_style(config, voice), size_px)
    from robopatient.face.pack import FacePack, resolve_identity
    folder = resolve_identity(config.pack, voice, config.identities)
    return FacePack(folder, config.crop, config.rotation_deg, config.scale)


__all__ = ["ActionUnits", "Face", "action_units", "drawn_style", "follow", "frame_index",
           "intensity_from_force", "load_face"]

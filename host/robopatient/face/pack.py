"""Face packs: a folder of PNG frames 0.png..N.png per identity (0 = neutral, N = full pain).

The reference layout (faces/white_male/0.png..100.png) loads as is. Frames are checked up
front (contiguous numbering, readable, one size), decoded lazily and cached; an optional crop,
rotation and scale (FaceConfig) are applied once per frame at decode time. Decoding uses QImage,
which is safe off the UI thread, so `preload()` can run in a worker.
"""

from __future__ import annotations

import re
import threading
from pathlib import Path

from PySide6.QtCore import QBuffer, QByteArray, QIODevice, QRect, Qt
from PySide6.QtGui import QImage, QImageReader, QTransform

from robopatient import files
from robopatient.errors import InputError, RobopatientError
from robopatient.face.units import frame_index

_FRAME = re.compile(r"^(\d+)\.png$", re.IGNORECASE)
MAX_PIXELS = 4096 * 4096  # a frame's size: far above a face on a kiosk screen, far below a bomb's


class FacePackError(RobopatientError):
    """A face pack that cannot be used; the message names the folder or frame."""


def frame_files(folder: str | Path) -> list[Path]:
    """The frames of one identity, in order; raises FacePackError if numbering has holes."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FacePackError(f"face pack folder {folder} does not exist")
    numbered = {int(m.group(1)): p for p in folder.iterdir() if (m := _FRAME.match(p.name)) and p.is_file()}
    if len(numbered) < 2:
        raise FacePackError(f"{folder}: a face pack needs frames 0.png..N.png (N >= 1); found {len(numbered)}")
    missing = sorted(set(range(max(numbered) + 1)) - set(numbered))
    if missing:
        shown = ", ".join(f"{k}.png" for k in missing[:5]) + (" ..." if len(missing) > 5 else "")
        raise FacePackError(f"{folder}: frames must be numbered 0..{max(numbered)} without gaps; missing {shown}")
    return [numbered[k] for k in range(len(numbered))]


def resolve_identity(pack: str | Path, voice: str, identities: dict[str, str] | None = None) -> Path:
    """The identity folder of `pack` for `voice`.

    Order: an explicit `identities[voice]`; a sub-folder named `voice`; one ending in `_voice`
    (white_male for male, not white_female); else the pack folder itself if it holds frames.
    """
    pack = Path(pack)
    if not pack.is_dir():
        raise FacePackError(f"face pack folder {pack} does not exist")
    if identities and voice in identities:
        folder = pack / identities[voice]
        if not folder.is_dir():
            raise FacePackError(f"{pack}: identity {identities[voice]!r} for voice {voice!r} does not exist")
        return folder
    subs = sorted(p for p in pack.iterdir() if p.is_dir())
    for p in subs:
        if p.name.lower() == voice.lower():
            return p
    for p in subs:
        if p.name.lower().endswith("_" + voice.lower()):
            return p
    if any(_FRAME.match(p.name) for p in pack.iterdir()):
        return pack
    names = ", ".join(p.name for p in subs) or "none"
    raise FacePackError(f"{pack}: no identity for voice {voice!r} (sub-folders: {names}); "
                        f"set [face] identities = {{ {voice} = \"FOLDER\" }}")


class FacePack:
    """One identity of a face pack; `image(intensity)` gives the cached frame for 0..100."""

    def __init__(self, folder: str | Path, crop: list[int] | None = None, rotation_deg: float = 0.0,
                 scale: float = 1.0):
        self.folder = Path(folder)
        self.files = frame_files(self.folder)
        self.name = self.folder.name
        self.levels = len(self.files)
        if scale <= 0:
            raise FacePackError(f"{self.folder}: face scale must be > 0, got {scale}")
        if crop and (len(crop) != 4 or crop[2] <= 0 or crop[3] <= 0):
            raise FacePackError(f"{self.folder}: crop must be [x, y, width, height] with a positive size, got {crop}")
        self.crop, self.rotation_deg, self.scale = (list(crop) if crop else None), float(rotation_deg), float(scale)
        self._source_size = self._read_size(self.files[0])
        if self.crop:
            x, y, w, h = self.crop
            sw, sh = self._source_size
            if x < 0 or y < 0 or x + w > sw or y + h > sh:
                raise FacePackError(f"{self.folder}: crop {self.crop} is outside the {sw} x {sh} frames")
        self._cache: dict[int, QImage] = {}
        self._lock = threading.Lock()
        self.size = self.frame(0).size().toTuple()

    @staticmethod
    def _bytes(path: Path) -> QByteArray:
        """The frame's bytes through the input gate (a regular file within the size limit)."""
        try:
            return QByteArray(files.read_bytes(path, "image"))
        except InputError as exc:
            raise FacePackError(str(exc)) from exc

    @classmethod
    def _read_size(cls, path: Path) -> tuple[int, int]:
        buffer = QBuffer()
        buffer.setData(cls._bytes(path))
        buffer.open(QIODevice.OpenModeFlag.ReadOnly)
        reader = QImageReader(buffer)
        size = reader.size()
        if not reader.canRead() or size.width() <= 0:
            raise FacePackError(f"{path}: not a readable PNG image ({reader.errorString()})")
        if size.width() * size.height() > MAX_PIXELS:  # read from the header, before any decoding
            raise FacePackError(f"{path}: {size.width()} x {size.height()} pixels, more than a face frame "
                                f"may have ({MAX_PIXELS})")
        return size.width(), size.height()

    def _decode(self, index: int) -> QImage:
        path = self.files[index]
        img = QImage.fromData(self._bytes(path))
        if img.isNull():
            raise FacePackError(f"{path}: not a readable PNG image")
        if (img.width(), img.height()) != self._source_size:
            raise FacePackError(f"{path}: {img.width()} x {img.height()} differs from frame 0 "
                                f"({self._source_size[0]} x {self._source_size[1]}); all frames must have one size")
        if self.crop:
            img = img.copy(QRect(*self.crop))
        if self.rotation_deg:
            img = img.transformed(QTransform().rotate(self.rotation_deg), Qt.TransformationMode.SmoothTransformation)
        if self.scale != 1.0:
            img = img.scaled(round(img.width() * self.scale), round(img.height() * self.scale),
                             Qt.AspectRatioMode.IgnoreAspectRatio, Qt.TransformationMode.SmoothTransformation)
        return img.convertToFormat(QImage.Format.Format_ARGB32_Premultiplied)

    def level(self, intensity: float) -> int:
        return frame_index(intensity, self.levels)

    def frame(self, index: int) -> QImage:
        if not 0 <= index < self.levels:
            raise IndexError(f"{self.folder}: frame {index} outside 0..{self.levels - 1}")
        with self._lock:
            img = self._cache.get(index)
        if img is None:
            img = self._decode(index)
            with self._lock:
                self._cache[index] = img
        return img

    def image(self, intensity: float) -> QImage:
        return self.frame(self.level(intensity))

    def preload(self) -> None:
        for k in range(self.levels):
            self.frame(k)

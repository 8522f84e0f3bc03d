"""A face's frames at the on-screen size, prepared in a worker thread so painting never scales.

Scaling a 500 px frame (or drawing the built-in face) costs 3-12 ms, too much inside a 60 Hz
frame while the force ramps through a new level every frame. So on every new size or face a
worker renders all levels at that size (QImage work is thread-safe); until a level is ready
the nearest ready one is shown. Memory is bounded: above FACE_CACHE_BYTES neighbouring
intensity levels share a frame (at 700 px all 101 levels fit; at 1400 px every 3rd level).
"""

from __future__ import annotations

import math
import threading
from concurrent.futures import Future, ThreadPoolExecutor

from PySide6.QtCore import Qt
from PySide6.QtGui import QImage

from robopatient.face import Face

FACE_CACHE_BYTES = 256 * 1024 * 1024


def level_step(levels: int, side: int, budget_bytes: int = FACE_CACHE_BYTES) -> int:
    """Keep every `step`-th level so that the cached frames fit the budget."""
    per_frame = max(side, 1) ** 2 * 4
    return max(1, math.ceil(levels * per_frame / budget_bytes))


class FaceFrames:
    def __init__(self, face: Face | None = None, budget_bytes: int = FACE_CACHE_BYTES):
        self.face = face
        self.side = 0
        self.budget = budget_bytes
        self.step = 1
        self._frames: dict[int, QImage] = {}
        self._lock = threading.Lock()
        self._generation = 0
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="face-frames")
        self._job: Future[None] | None = None

    # ------------------------------------------------------------------ configuration

    def set_face(self, face: Face | None) -> None:
        if face is not self.face:
            self.face = face
            self._restart()

    def set_side(self, side: int) -> None:
        if side != self.side:
            self.side = side
            self._restart()

    def _restart(self) -> None:
        with self._lock:
            self._generation += 1
            self._frames = {}
            gen = self._generation
        if self.face is None or self.side <= 0:
            return
        self.step = level_step(self.face.levels, self.side, self.budget)
        self._job = self._pool.submit(self._prepare_all, gen, self.face, self.side, self.step)

    # ------------------------------------------------------------------ rendering

    def _key(self, level: int, levels: int) -> int:
        """The cached level that stands for `level` (multiples of step, plus the last level)."""
        if self.step == 1 or level >= levels - 1:
            return level
        return min(int(round(level / self.step)) * self.step, levels - 1)

    @staticmethod
    def _render(face: Face, level: int, side: int) -> QImage:
        render = getattr(face, "render", None)
        if render is not None:  # a drawn face: draw at the final size, sharper than scaling
            return render(100.0 * level / max(face.levels - 1, 1), side)
        src = face.frame(level)
        if src.width() == side and src.height() == side:
            return src
        return src.scaled(side, side, Qt.AspectRatioMode.KeepAspectRatio, Qt.TransformationMode.SmoothTransformation)

    def _prepare_all(self, gen: int, face: Face, side: int, step: int) -> None:
        # From neutral upward: the levels shown at rest are ready first.
        keys = sorted({self._key(k, face.levels) for k in range(face.levels)})
        for k in keys:
            if self._generation != gen:
                return
            img = self._render(face, k, side)
            with self._lock:
                if self._generation != gen:
                    return
                self._frames[k] = img

    def ready(self) -> int:
        with self._lock:
            return len(self._frames)

    def wait_ready(self, timeout: float = 30.0) -> bool:
        """Block until every level is prepared (tests, benchmarks, screenshots)."""
        job = self._job
        if job is None:
            return True
        job.result(timeout=timeout)
        return True

    def image(self, intensity: float) -> QImage | None:
        face = self.face
        if face is None or self.side <= 0:
            return None
        key = self._key(face.level(intensity), face.levels)
        with self._lock:
            img = self._frames.get(key)
            if img is None and self._frames:  # not prepared yet: the nearest prepared level
                img = self._frames[min(self._frames, key=lambda k: abs(k - key))]
        if img is None:  # nothing prepared yet (first frame after a resize): render this one now
            img = self._render(face, key, self.side)
            with self._lock:
                self._frames.setdefault(key, img)
        return img

    def close(self) -> None:
        with self._lock:
            self._generation += 1
        self._pool.shutdown(wait=False, cancel_futures=True)

"""Keyboard and pointer input for the kiosk, whichever window has focus.

One application-wide event filter: the answer keys of the tablet keyboard ('1'/'0' by default)
and the demo's press key (Space) reach the session from any window; a lone Esc is swallowed in
the kiosk windows so nobody quits by accident. While the operator types into a text field
(participant id) the keys go to the field instead. Operator commands are modifier chords that act
only while the operator window is the active one (QShortcut, window context; UIConfig.shortcut_*):
the participant's keyboard types into the participant window, where they do nothing.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping

from PySide6.QtCore import QEvent, QObject, Qt, Signal
from PySide6.QtGui import QKeyEvent, QKeySequence, QShortcut
from PySide6.QtWidgets import QAbstractSpinBox, QApplication, QComboBox, QLineEdit, QPlainTextEdit, QTextEdit, QWidget


def _is_text_field(w) -> bool:
    if not isinstance(w, QWidget) or not w.isEnabled():
        return False
    if isinstance(w, QComboBox):
        return w.isEditable()
    if isinstance(w, (QTextEdit, QPlainTextEdit)):
        return not w.isReadOnly()
    return isinstance(w, (QLineEdit, QAbstractSpinBox))


def _typing(receiver: QObject) -> bool:
    """Is the key going to an enabled text field (the focus widget, or the receiver itself)?"""
    return _is_text_field(receiver) or _is_text_field(QApplication.focusWidget())


class KioskInput(QObject):
    """Install with `app.installEventFilter(KioskInput(...))`."""

    answer = Signal(str, float)  # key as typed, time.monotonic() when it arrived
    press = Signal(bool)  # demo press key held (True) / released (False)

    def __init__(self, answer_keys: Mapping[str, str], press_key: str = "", kiosk_windows: tuple[QWidget, ...] = (),
                 clock: Callable[[], float] = time.monotonic):
        super().__init__()
        self.answer_keys = dict(answer_keys)
        seq = QKeySequence(press_key) if press_key else QKeySequence()
        self.press_key = seq[0].key() if seq.count() else None  # type: ignore[index]  # stubs lack __getitem__
        self.kiosk_windows = kiosk_windows
        self._clock = clock
        self._held = False

    def eventFilter(self, obj: QObject, event: QEvent) -> bool:  # noqa: N802 (Qt name)
        kind = event.type()
        if kind not in (QEvent.Type.KeyPress, QEvent.Type.KeyRelease) or not isinstance(event, QKeyEvent) \
                or _typing(obj):
            return False
        # Keys arrive first at the QWindow and then at the focus widget: handle them once, at
        # whichever comes first, by consuming them.
        mods = event.modifiers() & ~Qt.KeyboardModifier.KeypadModifier
        if self.press_key is not None and event.key() == self.press_key and mods == Qt.KeyboardModifier.NoModifier:
            if not event.isAutoRepeat():
                held = kind == QEvent.Type.KeyPress
                if held != self._held:
                    self._held = held
                    self.press.emit(held)
            return True
        text = event.text()
        if text in self.answer_keys and mods == Qt.KeyboardModifier.NoModifier:
            if kind == QEvent.Type.KeyPress and not event.isAutoRepeat():
                self.answer.emit(text, self._clock())
            return True
        if event.key() == Qt.Key.Key_Escape and mods == Qt.KeyboardModifier.NoModifier and self._in_kiosk_window(obj):
            return True  # a lone Esc must not close a kiosk window
        return False

    def _in_kiosk_window(self, obj: QObject) -> bool:
        win = obj.window() if isinstance(obj, QWidget) else None
        if win is None:
            w = QApplication.activeWindow()
            win = w.window() if w is not None else None
        return win in self.kiosk_windows


def add_shortcut(parent: QWidget, sequence: str, handler: Callable[[], None]) -> QShortcut:
    """A shortcut of `parent`'s window only: it works while that window is active."""
    sc = QShortcut(QKeySequence(sequence), parent)
    sc.setContext(Qt.ShortcutContext.WindowShortcut)
    sc.activated.connect(handler)
    return sc

"""The console base: what the study's operator window and the teaching's instructor console share.

The window's state line, its message line, the device status box, the close guard of a kiosk
(the close button asks the controller, which may refuse) and the requests both consoles make
(abort, calibrate). A console only shows what it is given and emits requests.
"""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtGui import QFont
from PySide6.QtWidgets import QLabel, QMainWindow

from robopatient.config import Config
from robopatient.ui.kiosk.device_status import DeviceStatusBox


class ConsoleWindow(QMainWindow):
    abort_requested = Signal()
    calibrate_requested = Signal()
    close_requested = Signal()  # the window's close button: the controller decides

    def __init__(self, title: str, config: Config, state: str):
        super().__init__()
        self.setWindowTitle(title)
        self.config = config
        self.guard_close = False  # the kiosk: closing asks the controller (which may refuse)
        self.state_label = QLabel(state)
        self.state_label.setWordWrap(True)
        bold = QFont()
        bold.setBold(True)
        self.state_label.setFont(bold)
        self.message = QLabel("")
        self.message.setWordWrap(True)
        self.device = DeviceStatusBox()

    def closeEvent(self, event) -> None:  # noqa: N802 (Qt name)
        if self.guard_close:
            event.ignore()
            self.close_requested.emit()
            return
        self._before_close()
        super().closeEvent(event)

    def _before_close(self) -> None:
        """What a console closes with it (e.g. its dialogs)."""

    def show_shortcuts(self, text: str) -> None:
        """A permanent status-bar line (a temporary message is cleared by any status tip)."""
        self.statusBar().addWidget(QLabel(text))

    def show_message(self, text: str, error: bool = False) -> None:
        self.message.setText(f"<span style='color:#c0392b'>{text}</span>" if error else text)

    def show_state(self, text: str) -> None:
        self.state_label.setText(text)

    def show_status(self, st) -> None:
        """A sources.SourceStatus."""
        self.device.show_status(st)

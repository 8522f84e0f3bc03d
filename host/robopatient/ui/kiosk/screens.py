"""Which screen a window goes on, and putting it there (again when screens come and go)."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtGui import QGuiApplication
from PySide6.QtWidgets import QWidget


def gui_app() -> QGuiApplication:
    """The running Qt application (`instance()` is typed as its QCoreApplication base)."""
    app = QGuiApplication.instance()
    if not isinstance(app, QGuiApplication):
        raise RuntimeError("no Qt GUI application is running")
    return app


def pick_screen(screens: list, index: int, primary=None):
    """The configured screen, or the primary one when that screen is absent (unplugged projector)."""
    if 0 <= index < len(screens):
        return screens[index]
    return primary if primary is not None else (screens[0] if screens else None)


def place_window(window: QWidget, screen_index: int, *, fullscreen: bool, frameless: bool,
                 size: tuple[int, int] = (1280, 800), offset: tuple[int, int] = (0, 0)) -> None:
    screen = pick_screen(QGuiApplication.screens(), screen_index, QGuiApplication.primaryScreen())
    flags = window.windowFlags()
    wanted = (flags | Qt.WindowType.FramelessWindowHint) if frameless else (flags & ~Qt.WindowType.FramelessWindowHint)
    if wanted != flags:
        window.setWindowFlags(wanted)
    if screen is not None:
        geo = screen.availableGeometry()
        if window.windowHandle() is not None:
            window.windowHandle().setScreen(screen)
        # Headless renders: the asked size, not the dummy 800 px screen.
        if QGuiApplication.platformName() == "offscreen":
            window.resize(*size)
        else:
            window.resize(min(size[0], geo.width()), min(size[1], geo.height()))
        window.move(geo.x() + offset[0], geo.y() + offset[1])
    if fullscreen:
        window.showFullScreen()
    else:
        window.showNormal()


def place_kiosk_windows(screen_window: QWidget, operator_window: QWidget, ui, *, kiosk: bool,
                        windowed: bool) -> None:
    """The participant (or trainee) window and the operator (or instructor) window on their
    configured screens (UIConfig); the operator window offset when both share a screen."""
    place_window(screen_window, ui.participant_screen, fullscreen=ui.fullscreen and not windowed,
                 frameless=kiosk and not windowed, size=(1280, 800))
    op_screen = ui.participant_screen if ui.operator_screen < 0 else ui.operator_screen
    place_window(operator_window, op_screen, fullscreen=False, frameless=False, size=(1500, 900),
                 offset=(40, 40) if op_screen == ui.participant_screen else (0, 0))

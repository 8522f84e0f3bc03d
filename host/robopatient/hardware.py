"""The one kind of error for a device that is not there (the NI-DAQmx driver or device, the board,
a sound card, a display): its message names the cause and the remedy in one line.

Every command treats it alike (robopatient.cli): that line on stderr, exit status 2. The kiosk
does not exit for a missing force source: it shows the same message on the operator window and
keeps trying. For a missing sound card the rule is `audio.missing` (docs/commands.md)."""

from __future__ import annotations


class HardwareUnavailable(OSError):
    """A device a command needs is not there."""

    def line(self) -> str:
        """The cause and the remedy in one line (the message may go on with details, e.g. devices found)."""
        return str(self).splitlines()[0] if str(self) else type(self).__name__

"""The device status box of the operator windows (study console and instructor console)."""

from __future__ import annotations

from PySide6.QtWidgets import QFormLayout, QGroupBox, QLabel, QVBoxLayout


class DeviceStatusBox(QGroupBox):
    def __init__(self) -> None:
        super().__init__("Device")
        dv = QVBoxLayout(self)
        dform = QFormLayout()
        dv.addLayout(dform)
        self.labels: dict[str, QLabel] = {}
        for key, label in (("link", "Link"), ("rate", "Rate"), ("frames", "Frames"), ("drops", "Drops"),
                           ("errors", "CRC / framing"), ("reconnects", "Reconnects"), ("faults", "Faults")):
            self.labels[key] = QLabel("-")
            dform.addRow(label, self.labels[key])
        self.labels["message"] = QLabel("")
        self.labels["message"].setWordWrap(True)
        dv.addWidget(self.labels["message"])

    def show_status(self, st) -> None:
        """A sources.SourceStatus."""
        lab = self.labels
        state = getattr(st.state, "value", str(st.state))
        colour = "#27ae60" if state == "connected" else "#c0392b"
        lab["link"].setText(f"<span style='color:{colour}'>{state}</span> ({st.name})")
        lab["rate"].setText(f"{st.rate_hz:.1f} Hz (configured {st.configured_rate_hz:g})")
        lab["frames"].setText(str(st.frames))
        lab["drops"].setText(str(st.seq_gaps))
        lab["errors"].setText(f"{st.crc_errors} / {st.framing_errors}")
        lab["reconnects"].setText(str(st.reconnects))
        bad = [f"cell {i + 1} {'fault' if f else 'saturated'}" for i, (f, s) in
               enumerate(zip(st.faults, st.saturated)) if f or s]
        lab["faults"].setText(", ".join(bad) or "none")
        lab["message"].setText(st.message or "")

"""The study kiosk: the controller around one session engine, the participant window, the
operator console and what the participant window shows (view). It never imports ui.teach."""

"""What both kiosks share: the shell the controllers are built on (shell), the console base
(console), the live force feed, input, screens and windows, the painted-screen transform, the face
frames, the device status box, the calibration wizard, and what both modes do at start (start).
It imports neither study nor teach."""

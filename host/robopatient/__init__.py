"""Robopatient: palpation-training kiosk host program."""

__version__ = "0.1.0"

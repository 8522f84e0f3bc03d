"""`robopatient selftest`: the checks of a set-up (checks.py) and the command that runs them."""

"""Entry point of the PyInstaller bundle: the same `robopatient` command as the installed package."""

import multiprocessing
import sys

from robopatient.cli import main

if __name__ == "__main__":
    # A frozen program that ever starts a child process through multiprocessing needs this
    # (Windows spawns children by re-running the executable); a no-op otherwise.
    multiprocessing.freeze_support()
    sys.exit(main())

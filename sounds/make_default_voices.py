"""Regenerate the default pain vocalisations (deterministic) in the package data folder.

    python sounds/make_default_voices.py            # writes the WAVs to host/robopatient/data/voices
    python sounds/make_default_voices.py --check    # exit 1 if the committed WAVs differ

The acoustic model lives in robopatient.audio.synth (glottal source with an F0 contour, jitter
and shimmer; formant filters for /u/, /@/ and /a/; breath noise; an amplitude envelope).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
import soundfile as sf

from robopatient.audio import synth

HERE = Path(__file__).resolve().parents[1] / "host" / "robopatient" / "data" / "voices"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    args = parser.parse_args()
    if not args.check:
        for path in synth.write_default_voices(HERE):
            print(f"wrote {path.name} ({sf.info(path).duration:.2f} s)")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        differ = [p.name for p in synth.write_default_voices(tmp)
                  if not (HERE / p.name).is_file()
                  or not np.array_equal(sf.read(p, dtype="int16")[0],
                                        sf.read(HERE / p.name, dtype="int16")[0])]
    print("differ: " + ", ".join(differ) if differ else "the committed voices are up to date")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())

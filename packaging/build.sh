#!/usr/bin/env bash
# Build the one-folder bundle on Linux: dist/robopatient/ (and dist/robopatient-<version>-linux-x86_64.tar.gz
# with --archive). Windows: the same PyInstaller command in PowerShell, see docs/deployment.md.
#
#   packaging/build.sh [--archive] [--clean] [--dist DIR] [--work DIR]
#
# --clean drops PyInstaller's cache in the work folder (a rebuild without it reuses the analysis).
# Needs the project's .venv (scripts/setup) with the CPU torch wheel: pyinstaller bundles the torch
# that is installed, and a CUDA build would make the bundle several GB.
set -euo pipefail
cd "$(dirname "$0")/.."

DIST=dist
WORK=build/pyinstaller
ARCHIVE=0
CLEAN=()
while [ $# -gt 0 ]; do
  case "$1" in
    --archive) ARCHIVE=1 ;;
    --clean) CLEAN=(--clean) ;;
    --dist) DIST=$2; shift ;;
    --work) WORK=$2; shift ;;
    *) echo "usage: $0 [--archive] [--clean] [--dist DIR] [--work DIR]" >&2; exit 2 ;;
  esac
  shift
done

PY=${PYTHON:-.venv/bin/python}
if ! "$PY" -c "import torch, sys; sys.exit(0 if torch.version.cuda is None else 1)"; then
  echo "build.sh: the installed torch is a CUDA build; install the CPU wheel (pyproject.toml pins it)" >&2
  exit 1
fi

start=$(date +%s)
"$PY" -m PyInstaller --noconfirm "${CLEAN[@]}" --log-level WARN \
  --distpath "$DIST" --workpath "$WORK" packaging/robopatient.spec
echo "== built $DIST/robopatient in $(( $(date +%s) - start )) s, $(du -sh "$DIST/robopatient" | cut -f1)"

"$DIST/robopatient/robopatient" --version
if [ "$ARCHIVE" = 1 ]; then
  version=$("$DIST/robopatient/robopatient" --version | awk '{print $2}')
  tarball="$DIST/robopatient-$version-linux-$(uname -m).tar.gz"
  tar -C "$DIST" -czf "$tarball" robopatient
  echo "== $tarball $(du -sh "$tarball" | cut -f1)"
fi

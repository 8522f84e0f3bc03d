# PyInstaller spec: the one-folder Robopatient bundle for lab PCs (Windows) and the Linux kiosk.
#
#   packaging/build.sh                       (Linux; Windows: see docs/deployment.md)
#   pyinstaller --noconfirm packaging/robopatient.spec
#
# Output: dist/robopatient/ with the `robopatient` executable, `_internal/` (Python, CPU torch, Qt,
# the default voices in `_internal/robopatient/data/voices`) and, beside the executable, `robopatient.toml` (the
# default configuration to edit), `deploy/` (kiosk autostart recipes) and `docs/deployment.md`.
# Every platform difference of the bundle lives in this file. Today there is little: PyInstaller's
# hooks pick each platform's libraries (torch's DLLs or .so files, Qt's platform plugins, PortAudio
# from sounddevice's wheel on Windows and from the system on Linux), the executable gets `.exe` on
# Windows, and the filters below match destination paths the same way on both.

import re
import shutil
from pathlib import Path, PurePath

from PyInstaller.utils.hooks import collect_data_files

REPO = Path(SPECPATH).resolve().parent
NAME = "robopatient"

if not (REPO / "host" / "robopatient" / "data" / "voices" / "bank.toml").is_file():
    raise SystemExit("host/robopatient/data/voices/bank.toml is missing: the default voices must "
                     "exist before bundling (they are made by sounds/make_default_voices.py)")


def package_modules(root: Path, package: str) -> list[str]:
    """Every module of `package` by its files. cli.py imports each command's module by name at run
    time, so the analysis must be told; collect_submodules would skip folders without __init__.py."""
    names = []
    for py in sorted((root / package).rglob("*.py")):
        parts = py.relative_to(root).with_suffix("").parts
        names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


hiddenimports = package_modules(REPO / "host", "robopatient")

excludes = [
    # other Qt bindings (pyqtgraph and matplotlib probe for them) and GUI toolkits we do not use
    "PyQt5", "PyQt6", "PySide2", "tkinter", "_tkinter", "wx", "gi",
    # development tools that some libraries import optionally
    "IPython", "jupyter_client", "ipykernel", "pytest", "hypothesis", "sphinx", "black",
    # torch parts never used by a CPU kiosk (the optimiser still needs torch._dynamo)
    "torch.utils.tensorboard", "torch.utils.benchmark", "torch.utils.bottleneck", "torch.onnx",
    "tensorboard", "onnx", "onnxruntime", "triton", "sympy.testing",
    # PlatformIO (dev tool for the firmware) and its dependencies
    "platformio", "SCons",
]

# Collected files we drop (by destination path): torch's C++ test programs and tools in torch/bin
# (but `import torch` checks that torch_shm_manager is there, on Linux and macOS), its C++ tests,
# headers and CMake files, its test extension libraries; Qt translations (the UI is English).
DROP_PREFIXES = [
    ("torch", "test"), ("torch", "bin"), ("torch", "include"), ("torch", "share"),
    ("PySide6", "Qt", "translations"), ("PySide6", "Qt", "qml"), ("PySide6", "Qt", "metatypes"),
]
KEEP = {("torch", "bin", "torch_shm_manager")}
DROP_NAMES = {
    "libtorchbind_test", "libjitbackend_test", "libbackend_with_compiler", "libaoti_custom_ops",
    "torchbind_test", "jitbackend_test", "backend_with_compiler", "aoti_custom_ops",
    # Qt's GTK platform theme and the GTK stack it alone pulls in: a bundled GTK would load the
    # target desktop's GTK modules and themes, built for another GTK version; Qt's own theme is used.
    "libqgtk3", "libgtk-3", "libgdk-3", "libatk-1.0", "libatk-bridge-2.0", "libatspi", "libepoxy",
    "libcairo-gobject", "libgdk_pixbuf-2.0",
}
LIBRARY_SUFFIX = re.compile(r"\.(so(\.\d+)*|dll|pyd|dylib)$")


def _keep(entry) -> bool:
    parts = PurePath(entry[0]).parts
    if parts in KEEP:
        return True
    if any(parts[:len(p)] == p for p in DROP_PREFIXES):
        return False
    return LIBRARY_SUFFIX.sub("", parts[-1]) not in DROP_NAMES


a = Analysis(
    [str(REPO / "packaging" / "robopatient_main.py")],
    pathex=[str(REPO / "host")],
    binaries=[],
    datas=collect_data_files("robopatient"),
    hiddenimports=hiddenimports,
    excludes=excludes,
    noarchive=False,
)
a.binaries = [e for e in a.binaries if _keep(e)]
a.datas = [e for e in a.datas if _keep(e)]

pyz = PYZ(a.pure)

exe = EXE(
    pyz,
    a.scripts,
    [],
    exclude_binaries=True,
    name=NAME,
    console=True,  # a command-line program: selftest, session, analyze print to the terminal
    upx=False,  # UPX breaks Qt and torch libraries and slows start-up
    strip=False,  # strip can corrupt the patchelf-edited libraries of numpy/scipy wheels; torch's are stripped
    icon=None,
)

coll = COLLECT(exe, a.binaries, a.datas, strip=False, upx=False, name=NAME)

# Beside the executable, where a user finds them: the default configuration, the kiosk recipes
# and how to use them.
bundle = Path(DISTPATH) / NAME
shutil.copy2(REPO / "packaging" / "robopatient.toml", bundle / "robopatient.toml")
shutil.copytree(REPO / "deploy", bundle / "deploy", dirs_exist_ok=True)
(bundle / "docs").mkdir(exist_ok=True)
shutil.copy2(REPO / "docs" / "deployment.md", bundle / "docs" / "deployment.md")

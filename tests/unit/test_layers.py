"""The package's dependencies point one way: read every module's imports and check them against the layers.

    leaf modules (any layer may import them; they import only each other)
    protocol -> sources -> signal -> learning | audio | face | records -> engine_threads
      -> session | teaching -> ui | analysis | selftest -> cli

A module may import its own package, the leaf modules, and packages of earlier layers; packages of
one layer do not import each other, except for the pairs in SAME_LAYER_ALLOWED. Inside `ui`, the
study and the teaching kiosk (`ui.study`, `ui.teach`) do not import each other, and what they share
(`ui.kiosk`) imports neither. Command modules
(`cli.py`, `__main__.py` and every `cli_<verb>.py`) are the top layer wherever they live: a command
wires the layers together, and nothing but another command imports it. Imports inside functions
count as much as those at the top (a lazy import is still a dependency).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE_DIR = Path(__file__).resolve().parents[2] / "host" / "robopatient"

LEAF = "leaf"
CLI = "cli"
# Top-level module or package -> layer rank. A new top-level module must be given a row here.
LEAVES = {"robopatient", "robopatient.config", "robopatient.clock", "robopatient.reference_format",
          "robopatient.blocks", "robopatient.answers", "robopatient.progress",
          "robopatient.hardware", "robopatient.verdicts", "robopatient.transitions", "robopatient.errors",
          "robopatient.files"}
LEAF_PACKAGES = {"robopatient.config"}  # every module inside them is a leaf
LAYERS: dict[str, int] = {
    "protocol": 1,
    "sources": 2,
    "signal": 3,
    "learning": 4, "audio": 4, "face": 4,
    "records": 4,  # below both engines: their folders and writers, the trainee index, the xAPI outbox, LSL
    "engine_threads": 5,  # what both engines share: their parts, threads and link watch
    "session": 6, "teaching": 6,
    "ui": 7, "analysis": 7, "selftest": 7,
}
CLI_RANK = 8
# ui's folders: which of them each may import (its own always; `ui` itself holds only commands).
UI_FOLDERS = {"kiosk": {"kiosk"}, "study": {"kiosk", "study"}, "teach": {"kiosk", "teach"}}
# (importer, imported) packages of one layer that may depend on each other, one way only.
SAME_LAYER_ALLOWED = {
    ("ui", "analysis"),  # the operator window shows the analysis' measures; nothing imports ui
}


def module_name(path: Path, root: Path = PACKAGE_DIR) -> str:
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_package(name: str, modules: set[str]) -> bool:
    return any(m.startswith(name + ".") for m in modules)


def imported_modules(name: str, source: str, modules: set[str]) -> list[tuple[int, str]]:
    """(line, module) for every robopatient module that `source` (the module `name`) imports."""
    out = []
    package = name if is_package(name, modules) else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "robopatient"]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            if base.split(".")[0] != "robopatient":
                continue
            for a in node.names:  # `from robopatient.session import logs` imports a module
                sub = f"{base}.{a.name}"
                out.append((node.lineno, sub if sub in modules else base))
    return out


def rank(name: str) -> tuple[str, int]:
    """(package, rank) of a module: leaves and commands first, then by its top-level package."""
    last = name.rpartition(".")[2]
    if name in ("robopatient.cli", "robopatient.__main__") or last.startswith("cli_"):
        return CLI, CLI_RANK
    if name in LEAVES or name.rpartition(".")[0] in LEAF_PACKAGES:
        return LEAF, 0
    top = name.split(".")[1]
    if top not in LAYERS:
        raise KeyError(f"{name} is in no layer: give `{top}` a row in LAYERS (tests/unit/test_layers.py)")
    return top, LAYERS[top]


def violations(sources: dict[str, str]) -> list[str]:
    """Every import in `sources` ({module name: text}) that points against the layers."""
    modules = set(sources)
    found = []
    for name, text in sorted(sources.items()):
        pkg, r = rank(name)
        for line, target in sorted(set(imported_modules(name, text, modules))):
            tpkg, tr = rank(target)
            if pkg == CLI or tpkg == LEAF:
                continue
            if pkg == LEAF:
                found.append(f"{name}:{line} imports {target}: a leaf module imports no layer")
            elif tpkg == CLI:
                found.append(f"{name}:{line} imports {target}: only a command imports a command module")
            elif pkg != tpkg and not (tr < r or (tr == r and (pkg, tpkg) in SAME_LAYER_ALLOWED)):
                found.append(f"{name}:{line} imports {target}: {pkg} (layer {r}) may not use {tpkg} (layer {tr})")
            elif pkg == tpkg == "ui" and (folder := ui_folder(name)) and ui_folder(target) not in UI_FOLDERS[folder]:
                found.append(f"{name}:{line} imports {target}: ui.{folder} may not use ui.{ui_folder(target)}")
    return found


def ui_folder(name: str) -> str | None:
    """`kiosk`, `study` or `teach` for a module in one of ui's folders, else None."""
    parts = name.split(".")
    if len(parts) < 3 or parts[1] != "ui":
        return None
    if parts[2] not in UI_FOLDERS:
        raise KeyError(f"{name} is in no ui folder: give `{parts[2]}` a row in UI_FOLDERS")
    return parts[2]


def package_sources() -> dict[str, str]:
    return {module_name(p): p.read_text(encoding="utf-8") for p in sorted(PACKAGE_DIR.rglob("*.py"))}


def test_imports_follow_the_layers():
    found = violations(package_sources())
    assert not found, "imports against the layer order:\n  " + "\n  ".join(found)


def test_every_module_has_a_layer():
    for name in package_sources():
        rank(name)  # raises for a module outside the table


# The checker itself, on small made-up packages: each rule must be able to fail.

FAKE = {"robopatient": "", "robopatient.config": "", "robopatient.config.schema": "",
        "robopatient.config.loader": "", "robopatient.audio": "", "robopatient.audio.bank": "",
        "robopatient.protocol": "",
        "robopatient.protocol.frames": "", "robopatient.sources": "", "robopatient.sources.base": "",
        "robopatient.signal": "", "robopatient.signal.pipeline": "", "robopatient.session": "",
        "robopatient.session.logs": "", "robopatient.session.cli_run": "", "robopatient.teaching": "",
        "robopatient.teaching.engine": "", "robopatient.records": "", "robopatient.records.durable": "",
        "robopatient.face": "", "robopatient.face.drawn": "", "robopatient.engine_threads": "",
        "robopatient.ui": "", "robopatient.ui.study.view": "", "robopatient.ui.study": "",
        "robopatient.ui.teach": "", "robopatient.ui.teach.console": "", "robopatient.ui.kiosk": "",
        "robopatient.ui.kiosk.feed": "", "robopatient.ui.cli_kiosk": ""}


@pytest.mark.parametrize("module, text, bad", [
    ("robopatient.sources.base", "from robopatient.signal.pipeline import Pipeline", True),  # the old cycle
    ("robopatient.sources.base", "def f():\n    from robopatient.signal import pipeline", True),  # lazy
    ("robopatient.signal.pipeline", "from robopatient.sources.base import Source", False),
    ("robopatient.signal.pipeline", "from ..sources import base", False),  # relative, earlier layer
    ("robopatient.protocol.frames", "from .. import session", True),  # relative, later layer
    ("robopatient.session.logs", "import robopatient.teaching.engine", True),  # session never uses teaching
    ("robopatient.teaching.engine", "from robopatient.session import logs", True),  # ... nor teaching session
    ("robopatient.teaching.engine", "from robopatient.records import durable", False),  # both use records
    ("robopatient.records.durable", "from robopatient.session import logs", True),  # records knows no engine
    ("robopatient.records.durable", "from robopatient.face import drawn", True),  # nor its layer-mates
    ("robopatient.engine_threads", "from robopatient.signal import make_pipeline", False),  # below the engines
    ("robopatient.engine_threads", "from robopatient.session import logs", True),  # knows neither engine
    ("robopatient.session.logs", "from robopatient.ui import view", True),  # nothing uses ui
    ("robopatient.session.logs", "from robopatient.session import cli_run", True),  # a command
    ("robopatient.session.cli_run", "from robopatient.ui import view", False),  # commands wire anything
    ("robopatient.config", "from robopatient.protocol import frames", True),  # a leaf stays a leaf
    ("robopatient.protocol.frames", "from robopatient import config", False),
    ("robopatient.config.schema", "from robopatient.audio import bank", True),  # inside a leaf package
    ("robopatient.config.loader", "from robopatient.config.schema import Config", False),
    ("robopatient.ui.teach.console", "from robopatient.ui.kiosk import feed", False),  # shared kiosk parts
    ("robopatient.ui.teach.console", "from robopatient.ui.study.view import x", True),  # the modes stay apart
    ("robopatient.ui.study.view", "from robopatient.ui.teach import console", True),
    ("robopatient.ui.kiosk.feed", "from ..study import view", True),  # the shared parts know no mode
    ("robopatient.ui.cli_kiosk", "from robopatient.ui.teach import console", False),  # a command wires both
])
def test_checker_rules(module, text, bad):
    found = violations({**FAKE, module: text})
    assert bool(found) == bad, found


def test_checker_refuses_a_module_outside_the_table():
    with pytest.raises(KeyError, match="no layer"):
        violations({**FAKE, "robopatient.gadgets": ""})

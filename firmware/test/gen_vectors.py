#!/usr/bin/env python3
"""Turn the shared golden vectors (tests/vectors/protocol.json) into a C++ include for the
firmware's host tests: `gen_vectors.py protocol.json vectors.inc`.

Generated at build time (never committed) so the C++ and the Python tests always read the same
file. Field values are flattened in the JSON's order: integers into `ints`, reals into `reals`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def _c_bytes(hex_str: str) -> str:
    data = bytes.fromhex(hex_str)
    return "{" + ", ".join(f"0x{b:02x}" for b in data) + "}" if data else "{0}"


def _flatten(fields: dict) -> tuple[list[int], list[float]]:
    ints: list[int] = []
    reals: list[float] = []
    for name, value in fields.items():
        if name in ("type", "seq", "t_us"):
            continue
        for v in value if isinstance(value, list) else [value]:
            (reals if isinstance(v, float) else ints).append(v)
    return ints, reals


def render(vectors: dict) -> str:
    out = ["// Generated from tests/vectors/protocol.json by firmware/test/gen_vectors.py. Do not edit.",
           f"static const int kVectorsProtocolVersion = {int(vectors['protocol_version'])};"]
    valid_rows = []
    for i, v in enumerate(vectors["valid"]):
        f = v["fields"]
        ints, reals = _flatten(f)
        out.append(f"static const uint8_t v{i}_frame[] = {_c_bytes(v['frame_hex'])};")
        out.append(f"static const uint8_t v{i}_wire[] = {_c_bytes(v['wire_hex'])};")
        out.append(f"static const long long v{i}_ints[] = {{{', '.join(str(x) for x in ints) or '0'}}};")
        out.append(f"static const double v{i}_reals[] = {{{', '.join(repr(x) for x in reals) or '0'}}};")
        valid_rows.append(
            f'  {{"{v["name"]}", "{f["type"]}", {int(f["seq"])}u, {int(f["t_us"])}u, '
            f"v{i}_ints, {len(ints)}, v{i}_reals, {len(reals)}, "
            f"v{i}_frame, {len(bytes.fromhex(v['frame_hex']))}, v{i}_wire, {len(bytes.fromhex(v['wire_hex']))}}},")
    out.append("static const ValidVector kValidVectors[] = {")
    out += valid_rows
    out.append("};")
    bad_rows = []
    for i, v in enumerate(vectors["malformed"]):
        out.append(f"static const uint8_t m{i}_wire[] = {_c_bytes(v['wire_hex'])};")
        bad_rows.append(f'  {{"{v["name"]}", m{i}_wire, {len(bytes.fromhex(v["wire_hex"]))}, "{v["error"]}"}},')
    out.append("static const MalformedVector kMalformedVectors[] = {")
    out += bad_rows
    out.append("};")
    return "\n".join(out) + "\n"


def generate(src: Path, dst: Path) -> None:
    text = render(json.loads(src.read_text()))
    dst.parent.mkdir(parents=True, exist_ok=True)
    if not dst.exists() or dst.read_text() != text:
        dst.write_text(text)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: gen_vectors.py protocol.json vectors.inc")
    generate(Path(sys.argv[1]), Path(sys.argv[2]))

"""The golden vectors shared with the firmware's C++ tests."""

import json
from pathlib import Path

import pytest

from robopatient.protocol import FrameError, StreamDecoder, decode, encode, fields_of, frame_bytes, frame_from_fields

VECTORS = json.loads((Path(__file__).parents[1] / "vectors" / "protocol.json").read_text())


def _plain(d):
    return {k: (int(v) if hasattr(v, "__index__") and not isinstance(v, bool) and k != "type" else v)
            for k, v in d.items()}


@pytest.mark.parametrize("vec", VECTORS["valid"], ids=lambda v: v["name"])
def test_valid_vector_decodes_to_its_fields(vec):
    wire = bytes.fromhex(vec["wire_hex"])
    assert wire.endswith(b"\x00") and b"\x00" not in wire[:-1]
    frame = decode(wire[:-1])
    assert _plain(fields_of(frame)) == vec["fields"]


@pytest.mark.parametrize("vec", VECTORS["valid"], ids=lambda v: v["name"])
def test_fields_encode_to_the_vector_bytes(vec):
    frame = frame_from_fields(vec["fields"])
    assert frame_bytes(frame).hex() == vec["frame_hex"]
    assert encode(frame).hex() == vec["wire_hex"]


@pytest.mark.parametrize("vec", VECTORS["malformed"], ids=lambda v: v["name"])
def test_malformed_vector_gives_its_error(vec):
    wire = bytes.fromhex(vec["wire_hex"])
    with pytest.raises(FrameError) as e:
        decode(wire[:-1])
    assert e.value.kind == vec["error"]
    dec = StreamDecoder()
    assert dec.feed(wire) == []
    assert dec.stats.bytes_discarded == len(wire)
    assert (dec.stats.crc_errors == 1) == (vec["error"] == "crc")
    assert dec.stats.crc_errors + dec.stats.framing_errors == 1


def _crc_bitwise(data: bytes) -> int:
    # An independent CRC-16/CCITT-FALSE so the vectors are not only checked against themselves.
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def _cobs_decode_by_hand(packet: bytes) -> bytes:
    out, i = bytearray(), 0
    while i < len(packet):
        code = packet[i]
        out += packet[i + 1:i + code]
        i += code
        if code < 0xFF and i < len(packet):
            out.append(0)
    return bytes(out)


def test_crc_check_value_and_vectors_by_independent_code():
    assert _crc_bitwise(b"123456789") == 0x29B1
    for vec in VECTORS["valid"]:
        body = bytes.fromhex(vec["frame_hex"])
        assert _crc_bitwise(body[:-2]) == int.from_bytes(body[-2:], "little"), vec["name"]
        assert _cobs_decode_by_hand(bytes.fromhex(vec["wire_hex"])[:-1]) == body, vec["name"]

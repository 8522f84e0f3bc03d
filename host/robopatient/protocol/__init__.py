"""The board wire protocol (firmware/PROTOCOL.md): frame codec and streaming decoder."""

from robopatient.protocol.frames import (
    COMMAND_TYPES, PROTOCOL_VERSION, RATE_MAX_HZ, RATE_MIN_HZ, Ack, CalStatus, Diag, Frame,
    FrameError, FrameType, GetDiag, GetInfo, Info, LoadCal, Nack, Ping, Reason, ResetDiag, Sample,
    SaveCal, SetScale, Start, Status, Stop, Tare, crc16, decode, decode_body, encode,
    fields_of, frame_bytes, frame_from_fields, pack_status,
)
from robopatient.protocol.stream import StreamDecoder, StreamStats

__all__ = [
    "COMMAND_TYPES", "PROTOCOL_VERSION", "RATE_MAX_HZ", "RATE_MIN_HZ", "Ack", "CalStatus", "Diag",
    "Frame", "FrameError", "FrameType", "GetDiag", "GetInfo", "Info", "LoadCal", "Nack", "Ping",
    "Reason", "ResetDiag", "Sample", "SaveCal", "SetScale", "Start", "Status", "Stop", "Tare",
    "crc16", "decode", "decode_body", "encode", "fields_of", "frame_bytes",
    "frame_from_fields", "pack_status", "StreamDecoder", "StreamStats",
]

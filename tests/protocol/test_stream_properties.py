"""Property tests: round trips, and a streaming decoder that never raises and accounts for every byte."""

import dataclasses

from hypothesis import given, settings
from hypothesis import strategies as st

from robopatient.protocol import (
    Ack,
    Diag,
    GetDiag,
    GetInfo,
    Info,
    LoadCal,
    Nack,
    Ping,
    ResetDiag,
    Sample,
    SaveCal,
    SetScale,
    Start,
    Stop,
    StreamDecoder,
    Tare,
    decode,
    encode,
)

u8, u16, u32 = (st.integers(0, 2**b - 1) for b in (8, 16, 32))
i24 = st.integers(-(2**23), 2**23 - 1)
i32 = st.integers(-(2**31), 2**31 - 1)
f32 = st.floats(width=32, allow_nan=False)
four = lambda s: st.tuples(s, s, s, s)  # noqa: E731
head = dict(seq=u16, t_us=u32)

FRAMES = st.one_of(
    st.builds(Sample, counts=four(i24), status=u16, total_mn=i32, **head),
    st.builds(Diag, rate_dhz=four(u16), good=four(u32), saturated=four(u32), fault=four(u32),
              frames_sent=u32, uart_overruns=u16, rx_errors=u16, worst_loop_us=u16, uptime_s=u32,
              reset_cause=u8, **head),
    st.builds(Info, fw_version=st.tuples(u8, u8, u8), protocol=u8, board_id=u32, channels=u8,
              rate_hz=u16, streaming=u8, cal_status=u8, offsets=four(i32), scales=four(f32), **head),
    st.builds(Ack, cmd_seq=u16, cmd_type=u8, **head),
    st.builds(Nack, cmd_seq=u16, cmd_type=u8, reason=u8, **head),
    st.builds(Tare, n_samples=u16, **head),
    st.builds(SetScale, channel=u8, counts_per_n=f32, **head),
    st.builds(Start, rate_hz=u16, **head),
    *[st.builds(c, **head) for c in (Ping, GetInfo, SaveCal, LoadCal, Stop, ResetDiag, GetDiag)],
)


def _check_accounting(dec: StreamDecoder) -> None:
    s = dec.stats
    assert s.bytes_total == s.bytes_ok + s.bytes_discarded + dec.bytes_pending


@given(FRAMES)
def test_every_frame_type_round_trips(frame):
    wire = encode(frame)
    assert wire[-1] == 0 and 0 not in wire[:-1]
    assert decode(wire[:-1]) == frame


@given(st.binary(max_size=3000), st.lists(st.integers(1, 400), max_size=30))
def test_random_bytes_never_raise_and_are_accounted(data, cuts):
    dec = StreamDecoder()
    pos = 0
    for n in cuts + [len(data)]:
        dec.feed(data[pos:pos + n])
        pos += n
        _check_accounting(dec)


@settings(max_examples=200, derandomize=True)
@given(st.lists(FRAMES, min_size=1, max_size=40), st.data())
def test_corrupted_stream_recovers_at_next_valid_frame(frames, data):
    # Renumber so that the sequence is continuous, then corrupt some frames.
    frames = [dataclasses.replace(f, seq=i) for i, f in enumerate(frames)]
    wires = [encode(f) for f in frames]
    corrupt = data.draw(st.sets(st.integers(0, len(frames) - 1), max_size=len(frames)))
    stream = bytearray()
    for i, w in enumerate(wires):
        if i in corrupt:
            w = bytearray(w)
            pos = data.draw(st.integers(0, len(w) - 2))
            x = data.draw(st.integers(1, 255))
            # Never create a delimiter (that would split the frame in two bad ones).
            if w[pos] != x:
                w[pos] ^= x
            else:
                w[pos] = w[pos] ^ 0x80 if w[pos] != 0x80 else 0x01
            w = bytes(w)
        stream += w
    cuts = data.draw(st.lists(st.integers(1, 64), max_size=50))
    dec, got, pos = StreamDecoder(), [], 0
    for n in cuts + [len(stream)]:
        got += dec.feed(bytes(stream[pos:pos + n]))
        pos += n
        _check_accounting(dec)
    # Exact: a changed byte escapes CRC-16 only by a 2^-16 collision; derandomized, so no flakes.
    assert got == [f for i, f in enumerate(frames) if i not in corrupt]
    assert dec.stats.crc_errors + dec.stats.framing_errors == len(corrupt)
    assert dec.bytes_pending == 0
    assert dec.stats.bytes_ok == sum(len(w) for i, w in enumerate(wires) if i not in corrupt)
    assert dec.stats.bytes_discarded == sum(len(wires[i]) for i in corrupt)
    # Frames lost to corruption show up as sequence gaps, except at the very end of the stream.
    last_good = max((i for i in range(len(frames)) if i not in corrupt), default=None)
    if last_good is not None:
        first_good = min(i for i in range(len(frames)) if i not in corrupt)
        assert dec.stats.seq_gaps == sum(1 for i in corrupt if first_good < i < last_good)


def test_overlong_garbage_is_dropped_and_next_frame_decodes():
    dec = StreamDecoder()
    assert dec.feed(b"\x01" * 5000) == []
    assert dec.bytes_pending < 600
    frame = Ping(seq=3)
    got = dec.feed(b"\x00" + encode(frame))
    assert got == [frame]
    assert dec.stats.framing_errors >= 1
    _check_accounting(dec)


def test_sequence_gaps_count_missing_frames_across_wrap():
    dec = StreamDecoder()
    for seq in (65533, 65534, 1, 2, 5):
        dec.feed(encode(Sample(seq=seq)))
    assert dec.stats.seq_gaps == 2 + 2  # 65535, 0 missing; 3, 4 missing


def test_a_rebooted_board_is_a_restart_not_thousands_of_gaps():
    dec = StreamDecoder()
    for seq in (4000, 4001, 0, 1, 2):
        dec.feed(encode(Sample(seq=seq)))
    assert dec.stats.seq_gaps == 0 and dec.stats.restarts == 1


def test_resync_drops_a_partial_first_frame_without_an_error():
    wire = encode(Sample(seq=1)) + encode(Sample(seq=2))
    dec = StreamDecoder()
    dec.resync()
    got = dec.feed(wire[5:])  # the port opened in the middle of frame 1
    assert got == [Sample(seq=2)]
    assert dec.stats.crc_errors == dec.stats.framing_errors == 0
    _check_accounting(dec)

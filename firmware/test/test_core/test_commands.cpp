// The command parser on the golden command vectors, on every boundary of every argument, and on
// thousands of random and mutated packets (ASan/UBSan catch any read past the packet).
#include <math.h>
#include <string.h>

#include "bytes.h"
#include "check.h"
#include "commands.h"
#include "protocol.h"
#include "test_util.h"
#include "vectors.h"

namespace {

bool known_reason(uint8_t r) { return r <= rp::reason::kCalInvalid; }

rp::Command parse(const uint8_t* wire, size_t n) { return rp::parse_command(wire, n); }

rp::Command cmd(uint8_t type, uint16_t seq, const uint8_t* payload = 0, size_t n = 0, uint8_t version = rp::kProtocolVersion) {
  uint8_t pkt[400];
  size_t len = tu::command_packet(pkt, type, seq, payload, n, version);
  return rp::parse_command(pkt, len);
}

rp::Command tare(uint16_t n) {
  uint8_t p[2];
  rp::put_u16(p, n);
  return cmd(rp::type::kTare, 1, p, 2);
}

rp::Command set_scale(uint8_t ch, float v) {
  uint8_t p[5];
  p[0] = ch;
  rp::put_f32(p + 1, v);
  return cmd(rp::type::kSetScale, 2, p, 5);
}

rp::Command start(uint16_t rate) {
  uint8_t p[2];
  rp::put_u16(p, rate);
  return cmd(rp::type::kStart, 3, p, 2);
}

}  // namespace

TEST(command_vectors_parse_with_their_arguments) {
  int commands = 0;
  for (size_t i = 0; i < vec::kValid; ++i) {
    const vec::ValidVector& v = vec::kValidVectors[i];
    if (!rp::is_command(v.frame[0])) continue;
    ++commands;
    rp::Command c = parse(v.wire, v.wire_len - 1);
    CHECK_EQ(c.reason, rp::reason::kNone);
    CHECK_EQ(c.type, v.frame[0]);
    CHECK_EQ(c.seq, v.seq);
    if (c.type == rp::type::kTare) CHECK_EQ(c.n_samples, v.ints[0]);
    if (c.type == rp::type::kStart) CHECK_EQ(c.rate_hz, v.ints[0]);
    if (c.type == rp::type::kSetScale) {
      CHECK_EQ(c.channel, v.ints[0]);
      CHECK(c.counts_per_n == float(v.reals[0]));
    }
  }
  CHECK(commands >= 10);
}

TEST(board_frames_sent_to_the_board_are_unknown_type) {
  int short_ones = 0;
  for (size_t i = 0; i < vec::kValid; ++i) {
    const vec::ValidVector& v = vec::kValidVectors[i];
    if (rp::is_command(v.frame[0])) continue;
    rp::Command c = parse(v.wire, v.wire_len - 1);
    if (v.wire_len - 1 > rp::kMaxCommandPacket) {
      // Longer than any command: the board does not buffer it and calls it overlong.
      CHECK_EQ(c.reason, rp::reason::kBadFraming);
      CHECK_EQ(c.seq, rp::kUntrustedSeq);
      continue;
    }
    ++short_ones;
    CHECK_EQ(c.reason, rp::reason::kUnknownType);
    CHECK_EQ(c.seq, v.seq);  // CRC was good: seq and type are echoed
    CHECK_EQ(c.type, v.frame[0]);
  }
  CHECK(short_ones >= 2);  // ACK, NACK
}

TEST(malformed_vectors_map_to_nack_reasons) {
  for (size_t i = 0; i < vec::kMalformed; ++i) {
    const vec::MalformedVector& m = vec::kMalformedVectors[i];
    rp::Command c = parse(m.wire, m.wire_len - 1);
    const char* e = m.error;
    uint8_t want = !strcmp(e, "crc") ? rp::reason::kBadCrc
                 : !strcmp(e, "version") ? rp::reason::kBadVersion
                 : !strcmp(e, "type") ? rp::reason::kUnknownType
                 : !strcmp(e, "length") ? rp::reason::kBadLength
                 : rp::reason::kBadFraming;
    // A board-type frame of the wrong length is still "not a command".
    if (want == rp::reason::kBadLength && !rp::is_command(c.type)) want = rp::reason::kUnknownType;
    if (m.wire_len - 1 > rp::kMaxCommandPacket) want = rp::reason::kBadFraming;  // overlong
    CHECK_EQ(c.reason, want);
    if (want == rp::reason::kBadCrc || want == rp::reason::kBadFraming) {
      CHECK_EQ(c.seq, rp::kUntrustedSeq);
      CHECK_EQ(c.type, rp::kUntrustedType);
    }
  }
}

TEST(argument_boundaries) {
  CHECK_EQ(tare(0).reason, rp::reason::kOutOfRange);
  CHECK_EQ(tare(1).reason, rp::reason::kNone);
  CHECK_EQ(tare(1024).reason, rp::reason::kNone);
  CHECK_EQ(tare(1025).reason, rp::reason::kOutOfRange);
  CHECK_EQ(tare(65535).reason, rp::reason::kOutOfRange);

  CHECK_EQ(set_scale(0, 1.0f).reason, rp::reason::kNone);
  CHECK_EQ(set_scale(3, -1e7f).reason, rp::reason::kNone);
  CHECK_EQ(set_scale(3, 2205.25f).reason, rp::reason::kNone);
  CHECK_EQ(set_scale(4, 2205.25f).reason, rp::reason::kOutOfRange);
  CHECK_EQ(set_scale(255, 2205.25f).reason, rp::reason::kOutOfRange);
  CHECK_EQ(set_scale(0, 0.999f).reason, rp::reason::kOutOfRange);
  CHECK_EQ(set_scale(0, 0.0f).reason, rp::reason::kOutOfRange);
  CHECK_EQ(set_scale(0, -0.5f).reason, rp::reason::kOutOfRange);
  CHECK_EQ(set_scale(0, 1.01e7f).reason, rp::reason::kOutOfRange);
  CHECK_EQ(set_scale(0, INFINITY).reason, rp::reason::kOutOfRange);
  CHECK_EQ(set_scale(0, -INFINITY).reason, rp::reason::kOutOfRange);
  CHECK_EQ(set_scale(0, NAN).reason, rp::reason::kOutOfRange);

  CHECK_EQ(start(0).reason, rp::reason::kNone);
  CHECK_EQ(start(9).reason, rp::reason::kOutOfRange);
  CHECK_EQ(start(10).reason, rp::reason::kNone);
  CHECK_EQ(start(1000).reason, rp::reason::kNone);
  CHECK_EQ(start(1001).reason, rp::reason::kOutOfRange);
}

TEST(header_errors_echo_trusted_fields) {
  rp::Command c = cmd(rp::type::kPing, 77, 0, 0, rp::kProtocolVersion - 1);  // a host of the old protocol
  CHECK_EQ(c.reason, rp::reason::kBadVersion);
  CHECK_EQ(c.seq, 77);
  CHECK_EQ(c.type, rp::type::kPing);

  const uint8_t extra[1] = {0};
  c = cmd(rp::type::kStop, 78, extra, 1);
  CHECK_EQ(c.reason, rp::reason::kBadLength);
  CHECK_EQ(c.seq, 78);
  c = cmd(rp::type::kTare, 79, extra, 1);
  CHECK_EQ(c.reason, rp::reason::kBadLength);
  c = cmd(0x7E, 80);
  CHECK_EQ(c.reason, rp::reason::kUnknownType);
  CHECK_EQ(c.type, 0x7E);
  c = cmd(0x1A, 81);  // the first type after the command range
  CHECK_EQ(c.reason, rp::reason::kUnknownType);
}

TEST(crc_error_is_bad_crc_with_untrusted_fields) {
  uint8_t pkt[32];
  size_t n = tu::command_packet(pkt, rp::type::kPing, 5);
  pkt[n - 1] ^= 0x40;  // last CRC byte (never a COBS code here)
  rp::Command c = parse(pkt, n);
  CHECK_EQ(c.reason, rp::reason::kBadCrc);
  CHECK_EQ(c.seq, rp::kUntrustedSeq);
  CHECK_EQ(c.type, rp::kUntrustedType);
}

TEST(overlong_packet_is_bad_framing) {
  uint8_t pkt[200];
  memset(pkt, 0x01, sizeof pkt);
  rp::Command c = parse(pkt, rp::kMaxCommandPacket + 1);
  CHECK_EQ(c.reason, rp::reason::kBadFraming);
  CHECK_EQ(c.seq, rp::kUntrustedSeq);
  c = parse(pkt, sizeof pkt);
  CHECK_EQ(c.reason, rp::reason::kBadFraming);
}

TEST(random_packets_always_get_a_reason) {
  tu::Rng rng(1);
  int nacked = 0;
  for (int i = 0; i < 20000; ++i) {
    // Exact-size heap buffers, so ASan flags any read past the packet.
    size_t n = rng.below(40);
    uint8_t* pkt = new uint8_t[n ? n : 1];
    for (size_t j = 0; j < n; ++j) pkt[j] = uint8_t(rng.next() | 1);  // no 0x00 between delimiters
    if (n && rng.below(3) == 0) pkt[0] = uint8_t(1 + rng.below(n));    // often a plausible COBS code
    rp::Command c = parse(pkt, n);
    delete[] pkt;
    CHECK(known_reason(c.reason));
    if (c.reason != rp::reason::kNone) ++nacked;
    if (c.reason == rp::reason::kBadCrc || c.reason == rp::reason::kBadFraming) {
      CHECK_EQ(c.seq, rp::kUntrustedSeq);
      CHECK_EQ(c.type, rp::kUntrustedType);
    }
  }
  CHECK_EQ(nacked, 20000);  // a random packet passing a 16-bit CRC and the header is ~1e-9
}

TEST(every_single_bit_flip_of_every_command_is_refused) {
  int flips = 0;
  for (size_t i = 0; i < vec::kValid; ++i) {
    const vec::ValidVector& v = vec::kValidVectors[i];
    if (!rp::is_command(v.frame[0])) continue;
    size_t n = v.wire_len - 1;
    for (size_t byte = 0; byte < n; ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        uint8_t* pkt = new uint8_t[n];
        memcpy(pkt, v.wire, n);
        pkt[byte] ^= uint8_t(1u << bit);
        rp::Command c = parse(pkt, n);
        delete[] pkt;
        ++flips;
        CHECK(c.reason != rp::reason::kNone);
        CHECK(known_reason(c.reason));
      }
    }
  }
  CHECK(flips > 500);
}

TEST(truncations_of_every_command_are_refused) {
  for (size_t i = 0; i < vec::kValid; ++i) {
    const vec::ValidVector& v = vec::kValidVectors[i];
    if (!rp::is_command(v.frame[0])) continue;
    for (size_t n = 1; n + 1 < v.wire_len; ++n) {
      uint8_t* pkt = new uint8_t[n];
      memcpy(pkt, v.wire, n);
      rp::Command c = parse(pkt, n);
      delete[] pkt;
      CHECK(c.reason != rp::reason::kNone);
    }
  }
}

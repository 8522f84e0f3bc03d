// The codec against the shared golden vectors (tests/vectors/protocol.json), plus COBS and CRC
// edge cases whose expected bytes come from the host's reference `cobs` package.
#include <math.h>
#include <string.h>

#include "check.h"
#include "cobs.h"
#include "crc16.h"
#include "frame_codec.h"
#include "protocol.h"
#include "vectors.h"

namespace {

using vec::ValidVector;
using vec::MalformedVector;
using vec::kValidVectors;
using vec::kMalformedVectors;
using vec::kValid;
using vec::kMalformed;

bool is(const ValidVector& v, const char* t) { return strcmp(v.type, t) == 0; }

// Payload of a board frame from the vector's fields, through the firmware's own packers.
// Returns -1 for command vectors (the board never encodes those).
int pack_from_fields(const ValidVector& v, uint8_t* p) {
  const long long* x = v.ints;
  if (is(v, "SAMPLE")) {
    rp::SampleFields f;
    for (int k = 0; k < 4; ++k) f.counts[k] = int32_t(x[k]);
    f.status = uint16_t(x[4]);
    f.total_mn = int32_t(x[5]);
    return rp::pack_sample(p, f);
  }
  if (is(v, "DIAG")) {
    rp::DiagFields f;
    for (int k = 0; k < 4; ++k) {
      f.rate_dhz[k] = uint16_t(x[k]);
      f.good[k] = uint32_t(x[4 + k]);
      f.saturated[k] = uint32_t(x[8 + k]);
      f.fault[k] = uint32_t(x[12 + k]);
    }
    f.frames_sent = uint32_t(x[16]);
    f.uart_overruns = uint16_t(x[17]);
    f.rx_errors = uint16_t(x[18]);
    f.worst_loop_us = uint16_t(x[19]);
    f.uptime_s = uint32_t(x[20]);
    f.reset_cause = uint8_t(x[21]);
    for (int k = 0; k < 4; ++k) f.desync[k] = uint32_t(x[22 + k]);
    return rp::pack_diag(p, f);
  }
  if (is(v, "INFO")) {
    rp::InfoFields f;
    for (int i = 0; i < 3; ++i) f.fw_version[i] = uint8_t(x[i]);
    f.protocol = uint8_t(x[3]);
    f.board_id = uint32_t(x[4]);
    f.channels = uint8_t(x[5]);
    f.rate_hz = uint16_t(x[6]);
    f.streaming = uint8_t(x[7]);
    f.cal_status = uint8_t(x[8]);
    for (int k = 0; k < 4; ++k) {
      f.offsets[k] = int32_t(x[9 + k]);
      f.scales[k] = float(v.reals[k]);
    }
    return rp::pack_info(p, f);
  }
  if (is(v, "ACK")) return rp::pack_ack(p, uint16_t(x[0]), uint8_t(x[1]));
  if (is(v, "NACK")) return rp::pack_nack(p, uint16_t(x[0]), uint8_t(x[1]), uint8_t(x[2]));
  return -1;
}

}  // namespace

TEST(vectors_present) {
  CHECK_EQ(vec::kVectorsProtocolVersion, rp::kProtocolVersion);
  CHECK(kValid >= 10);
  CHECK(kMalformed >= 5);
}

TEST(crc16_check_value) {
  const uint8_t msg[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  CHECK_EQ(rp::crc16(msg, sizeof msg), 0x29B1);
}

TEST(board_frames_encode_to_vector_bytes) {
  int board_frames = 0;
  for (size_t i = 0; i < kValid; ++i) {
    const ValidVector& v = kValidVectors[i];
    uint8_t payload[rp::kMaxFrame];
    int n = pack_from_fields(v, payload);
    if (n < 0) continue;
    ++board_frames;
    uint8_t type = v.frame[0];
    CHECK_EQ(n, rp::payload_size(type));
    uint8_t body[rp::kMaxFrame];
    size_t len = rp::build_body(body, type, v.seq, v.t_us, payload, size_t(n));
    CHECK_EQ(len, v.frame_len);
    CHECK(memcmp(body, v.frame, len) == 0);
    uint8_t wire[rp::kMaxBoardWire];
    size_t w = rp::build_wire(wire, type, v.seq, v.t_us, payload, size_t(n));
    CHECK_EQ(w, v.wire_len);
    CHECK(memcmp(wire, v.wire, w) == 0);
  }
  CHECK(board_frames >= 5);
}

TEST(every_valid_vector_decodes) {
  for (size_t i = 0; i < kValid; ++i) {
    const ValidVector& v = kValidVectors[i];
    CHECK_EQ(v.wire[v.wire_len - 1], 0x00);
    uint8_t scratch[rp::kMaxFrame + 2];
    rp::FrameView f;
    uint8_t err = rp::decode_packet(v.wire, v.wire_len - 1, scratch, sizeof scratch, &f);
    if (err != rp::decode_error::kOk) printf("  vector %s: %s\n", v.name, rp::decode_error_name(err));
    CHECK_EQ(err, rp::decode_error::kOk);
    CHECK_EQ(f.seq, v.seq);
    CHECK_EQ(f.t_us, v.t_us);
    CHECK_EQ(f.type, v.frame[0]);
    CHECK_EQ(f.payload_len + rp::kMinFrame, v.frame_len);
    CHECK(memcmp(scratch, v.frame, v.frame_len) == 0);
    // COBS on its own reproduces the wire bytes too.
    uint8_t enc[rp::kMaxFrame + 4];
    size_t e = rp::cobs_encode(v.frame, v.frame_len, enc);
    CHECK_EQ(e + 1, v.wire_len);
    CHECK(memcmp(enc, v.wire, e) == 0);
  }
}

TEST(malformed_vectors_give_their_error_kind) {
  for (size_t i = 0; i < kMalformed; ++i) {
    const MalformedVector& m = kMalformedVectors[i];
    uint8_t scratch[rp::kMaxFrame + 2];
    rp::FrameView f;
    uint8_t err = rp::decode_packet(m.wire, m.wire_len - 1, scratch, sizeof scratch, &f);
    if (strcmp(rp::decode_error_name(err), m.error) != 0) {
      printf("  vector %s: got %s, want %s\n", m.name, rp::decode_error_name(err), m.error);
    }
    CHECK(strcmp(rp::decode_error_name(err), m.error) == 0);
  }
}

TEST(cobs_long_runs_match_reference) {
  // Expected lengths and block codes from Python's `cobs` package (the host's reference).
  uint8_t in[600], enc[620], dec[600];
  memset(in, 1, sizeof in);
  size_t e = rp::cobs_encode(in, 254, enc);
  CHECK_EQ(e, 255);  // 0xFF block, no trailing empty block
  CHECK_EQ(enc[0], 0xFF);
  e = rp::cobs_encode(in, 255, enc);
  CHECK_EQ(e, 257);
  CHECK_EQ(enc[255], 0x02);
  in[300] = 0;
  e = rp::cobs_encode(in, 301, enc);
  CHECK_EQ(e, 303);
  CHECK_EQ(enc[255], 0x2F);
  int d = rp::cobs_decode(enc, e, dec, sizeof dec);
  CHECK_EQ(d, 301);
  CHECK(memcmp(dec, in, 301) == 0);
}

TEST(cobs_round_trip_random) {
  uint32_t s = 12345;
  for (int iter = 0; iter < 3000; ++iter) {
    uint8_t in[300], enc[320], dec[300];
    s = s * 1103515245u + 12345u;
    size_t n = (s >> 16) % 300;
    for (size_t i = 0; i < n; ++i) {
      s = s * 1103515245u + 12345u;
      uint8_t b = uint8_t(s >> 24);
      in[i] = (s & 0x300) ? b : 0;  // plenty of zeros
    }
    size_t e = rp::cobs_encode(in, n, enc);
    CHECK(e <= rp::cobs_max_encoded(n));
    for (size_t i = 0; i < e; ++i) CHECK(enc[i] != 0);
    int d = rp::cobs_decode(enc, e, dec, sizeof dec);
    CHECK_EQ(d, int(n));
    CHECK(memcmp(dec, in, n) == 0);
    // Too small an output buffer is an error, never an overflow (ASan watches).
    if (n > 1) CHECK_EQ(rp::cobs_decode(enc, e, dec, n - 1), -1);
  }
}

TEST(cobs_rejects_zero_and_truncation) {
  const uint8_t zero_inside[] = {0x03, 0x11, 0x00};
  uint8_t out[8];
  CHECK_EQ(rp::cobs_decode(zero_inside, sizeof zero_inside, out, sizeof out), -1);
  const uint8_t code_zero[] = {0x00};
  CHECK_EQ(rp::cobs_decode(code_zero, 1, out, sizeof out), -1);
  const uint8_t past_end[] = {0x05, 0x11, 0x22};
  CHECK_EQ(rp::cobs_decode(past_end, sizeof past_end, out, sizeof out), -1);
}

TEST(decode_reports_short_and_overlong) {
  uint8_t scratch[16];
  rp::FrameView f;
  const uint8_t tiny[] = {0x02, 0x10};
  CHECK_EQ(rp::decode_packet(tiny, sizeof tiny, scratch, sizeof scratch, &f), rp::decode_error::kShort);
  uint8_t big[40];
  memset(big, 0x01, sizeof big);
  big[0] = 0x28;  // a 39-byte block: longer than the 16-byte scratch
  CHECK_EQ(rp::decode_packet(big, sizeof big, scratch, sizeof scratch, &f), rp::decode_error::kCobs);
}

TEST(build_wire_refuses_oversized_payload) {
  uint8_t payload[rp::kDiagPayload + 1] = {0};
  uint8_t wire[rp::kMaxBoardWire];
  CHECK_EQ(rp::build_wire(wire, rp::type::kDiag, 0, 0, payload, sizeof payload), 0);
}

#include "commands.h"

#include <math.h>

#include "bytes.h"
#include "frame_codec.h"
#include "protocol.h"

namespace rp {

namespace {

uint8_t reason_for(uint8_t err) {
  switch (err) {
    case decode_error::kCrc: return reason::kBadCrc;
    case decode_error::kVersion: return reason::kBadVersion;
    case decode_error::kType: return reason::kUnknownType;
    case decode_error::kLength: return reason::kBadLength;
    default: return reason::kBadFraming;  // cobs, short, overlong
  }
}

bool scale_in_range(float v) {
  float a = fabsf(v);
  return a >= kScaleMinAbs && a <= kScaleMaxAbs;  // false for NaN and infinities too
}

}  // namespace

Command parse_command(const uint8_t* packet, size_t n) {
  Command c;
  memset(&c, 0, sizeof c);
  c.type = kUntrustedType;
  c.seq = kUntrustedSeq;
  uint8_t scratch[kMaxCommandPacket];
  FrameView f;
  uint8_t err = n > kMaxCommandPacket ? uint8_t(decode_error::kCobs)
                                      : decode_packet(packet, n, scratch, sizeof scratch, &f);
  c.decode_err = err;
  if (err == decode_error::kOk || err >= decode_error::kVersion) {
    // The CRC passed: seq and type are the sender's and can be echoed.
    c.type = f.type;
    c.seq = f.seq;
  }
  if (err == decode_error::kOk || err == decode_error::kLength) {
    if (!is_command(f.type)) err = decode_error::kType;  // a board frame sent to the board
  }
  if (err != decode_error::kOk) {
    c.reason = reason_for(err);
    return c;
  }
  const uint8_t* p = f.payload;
  switch (f.type) {
    case type::kTare:
      c.n_samples = get_u16(p);
      if (c.n_samples < kTareMin || c.n_samples > kTareMax) c.reason = reason::kOutOfRange;
      break;
    case type::kSetScale:
      c.channel = p[0];
      c.counts_per_n = get_f32(p + 1);
      if (c.channel >= kChannels || !scale_in_range(c.counts_per_n)) c.reason = reason::kOutOfRange;
      break;
    case type::kStart:
      c.rate_hz = get_u16(p);
      if (c.rate_hz != 0 && (c.rate_hz < kRateMinHz || c.rate_hz > kRateMaxHz)) c.reason = reason::kOutOfRange;
      break;
    default:
      break;
  }
  return c;
}

}  // namespace rp

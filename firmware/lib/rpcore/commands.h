// Command parser: one received packet -> a valid command or the NACK it deserves.
#pragma once
#include <stddef.h>
#include <stdint.h>

namespace rp {

// The longest command on the wire (SET_SCALE: 15 bytes, COBS 16); anything longer is overlong.
const uint8_t kMaxCommandPacket = 24;

struct Command {
  uint8_t reason;     // reason::kNone for a valid command, else the NACK reason
  uint8_t type;       // command type (kUntrustedType when the frame could not be trusted)
  uint16_t seq;       // command seq (kUntrustedSeq likewise)
  uint8_t decode_err; // decode_error kind (kOk when the frame decoded)
  // Arguments (only the ones of `type` are meaningful).
  uint16_t n_samples; // TARE
  uint8_t channel;    // SET_SCALE
  float counts_per_n; // SET_SCALE
  uint16_t rate_hz;   // START
};

// Parse one packet (between delimiters, without them). Never reads past `n`; a packet longer
// than kMaxCommandPacket is refused as BAD_FRAMING without being read at all.
Command parse_command(const uint8_t* packet, size_t n);

}  // namespace rp

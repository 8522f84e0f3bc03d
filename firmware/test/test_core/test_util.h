// Helpers shared by the tests: command packets, a deterministic PRNG.
#pragma once
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "bytes.h"
#include "cobs.h"
#include "crc16.h"
#include "protocol.h"

namespace tu {

// A host->board packet (COBS, without the 0x00). Returns its length.
inline size_t command_packet(uint8_t* out, uint8_t type, uint16_t seq, const uint8_t* payload = 0,
                             size_t n = 0, uint8_t version = rp::kProtocolVersion) {
  uint8_t body[300];
  body[0] = type;
  body[1] = version;
  rp::put_u16(body + 2, seq);
  rp::put_u32(body + 4, 0);
  if (n) memcpy(body + 8, payload, n);
  rp::put_u16(body + 8 + n, rp::crc16(body, 8 + n));
  return rp::cobs_encode(body, 10 + n, out);
}

struct Rng {
  uint32_t s;
  explicit Rng(uint32_t seed) : s(seed ? seed : 1) {}
  uint32_t next() {  // xorshift32
    s ^= s << 13;
    s ^= s >> 17;
    s ^= s << 5;
    return s;
  }
  uint32_t below(uint32_t n) { return next() % n; }
};

}  // namespace tu

// The shared golden vectors, generated into vectors.inc from tests/vectors/protocol.json.
#pragma once
#include <stddef.h>
#include <stdint.h>
#include <string.h>

namespace vec {

struct ValidVector {
  const char* name;
  const char* type;
  uint16_t seq;
  uint32_t t_us;
  const long long* ints;  // field values in the JSON's order, lists flattened
  size_t n_ints;
  const double* reals;
  size_t n_reals;
  const uint8_t* frame;   // header + payload + CRC
  size_t frame_len;
  const uint8_t* wire;    // COBS + 0x00
  size_t wire_len;
};

struct MalformedVector {
  const char* name;
  const uint8_t* wire;
  size_t wire_len;
  const char* error;
};

#include "vectors.inc"

const size_t kValid = sizeof kValidVectors / sizeof kValidVectors[0];
const size_t kMalformed = sizeof kMalformedVectors / sizeof kMalformedVectors[0];

inline const ValidVector* find(const char* name) {
  for (size_t i = 0; i < kValid; ++i)
    if (strcmp(kValidVectors[i].name, name) == 0) return &kValidVectors[i];
  return 0;
}

}  // namespace vec

#include "hx711.h"

namespace rp {

void decode_burst(const uint8_t snaps[kDataBits], int32_t out[kChannels]) {
  // Byte by byte, all four chips at once, with constant shifts: on the AVR, 8-bit shifts by a
  // constant are single instructions while 32-bit or variable ones are loops.
  uint8_t bytes[kChannels][3];
  for (uint8_t j = 0; j < 3; ++j) {
    uint8_t v0 = 0, v1 = 0, v2 = 0, v3 = 0;
    for (uint8_t i = 0; i < 8; ++i) {
      uint8_t s = snaps[8 * j + i];
      v0 = uint8_t((v0 << 1) | (s & 1));
      v1 = uint8_t((v1 << 1) | ((s >> 1) & 1));
      v2 = uint8_t((v2 << 1) | ((s >> 2) & 1));
      v3 = uint8_t((v3 << 1) | ((s >> 3) & 1));
    }
    bytes[0][j] = v0;
    bytes[1][j] = v1;
    bytes[2][j] = v2;
    bytes[3][j] = v3;
  }
  for (uint8_t k = 0; k < kChannels; ++k) {
    out[k] = sign_extend24((uint32_t(bytes[k][0]) << 16) | (uint32_t(bytes[k][1]) << 8) | bytes[k][2]);
  }
}

}  // namespace rp

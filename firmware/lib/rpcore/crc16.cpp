#include "crc16.h"

#ifdef __AVR__
#include <util/crc16.h>  // avr-libc's hand-tuned update; same polynomial, MSB first
#endif

namespace rp {

uint16_t crc16(const uint8_t* data, size_t n, uint16_t crc) {
  for (size_t i = 0; i < n; ++i) {
#ifdef __AVR__
    crc = _crc_xmodem_update(crc, data[i]);
#else
    // The textbook MSB-first loop: the host has no avr-libc, and speed does not matter here.
    crc ^= uint16_t(data[i]) << 8;
    for (uint8_t b = 0; b < 8; ++b) crc = (crc & 0x8000) ? uint16_t((crc << 1) ^ 0x1021) : uint16_t(crc << 1);
#endif
  }
  return crc;
}

}  // namespace rp

// COBS (Consistent Overhead Byte Stuffing). Written by hand: avr-libc has no COBS and the
// algorithm is a dozen lines; the golden vectors pin it to the host's `cobs` package.
#pragma once
#include <stddef.h>
#include <stdint.h>

namespace rp {

// Worst-case encoded size of n bytes (without the 0x00 delimiter).
inline size_t cobs_max_encoded(size_t n) { return n + n / 254 + 1; }

// Encode n bytes into out (room for cobs_max_encoded(n)); returns the encoded length.
size_t cobs_encode(const uint8_t* in, size_t n, uint8_t* out);

// Decode one packet (no delimiter) into out (cap bytes). Returns the decoded length, or -1 for
// a COBS error (zero byte, a code pointing past the end) or an output longer than cap.
int cobs_decode(const uint8_t* in, size_t n, uint8_t* out, size_t cap);

}  // namespace rp

#include "cobs.h"

namespace rp {

size_t cobs_encode(const uint8_t* in, size_t n, uint8_t* out) {
  size_t code_at = 0, o = 1;
  uint8_t code = 1;
  for (size_t i = 0; i < n; ++i) {
    if (in[i] == 0) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
      continue;
    }
    out[o++] = in[i];
    // A full block of 254 non-zero bytes carries no implied zero; like the host's `cobs`
    // package, open the next block only if input remains.
    if (++code == 0xFF && i + 1 < n) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
    }
  }
  out[code_at] = code;
  return o;
}

int cobs_decode(const uint8_t* in, size_t n, uint8_t* out, size_t cap) {
  size_t i = 0, o = 0;
  while (i < n) {
    uint8_t code = in[i++];
    if (code == 0) return -1;
    size_t end = i + code - 1;
    if (end > n) return -1;
    if (o + (end - i) > cap) return -1;
    while (i < end) {
      if (in[i] == 0) return -1;
      out[o++] = in[i++];
    }
    if (i < n && code < 0xFF) {
      if (o >= cap) return -1;
      out[o++] = 0;
    }
  }
  return int(o);
}

}  // namespace rp

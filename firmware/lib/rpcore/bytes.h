// Little-endian field access. Explicit shifts rather than memcpy of structs, so the layout
// does not depend on the compiler's padding or the CPU's byte order.
#pragma once
#include <stdint.h>
#include <string.h>

namespace rp {

inline void put_u16(uint8_t* p, uint16_t v) { p[0] = uint8_t(v); p[1] = uint8_t(v >> 8); }
inline void put_u32(uint8_t* p, uint32_t v) {
  p[0] = uint8_t(v); p[1] = uint8_t(v >> 8); p[2] = uint8_t(v >> 16); p[3] = uint8_t(v >> 24);
}
inline void put_i24(uint8_t* p, int32_t v) {
  uint32_t u = uint32_t(v);
  p[0] = uint8_t(u); p[1] = uint8_t(u >> 8); p[2] = uint8_t(u >> 16);
}
inline void put_f32(uint8_t* p, float v) {  // IEEE-754 single on both avr-gcc and x86
  uint32_t u;
  memcpy(&u, &v, 4);
  put_u32(p, u);
}
inline uint16_t get_u16(const uint8_t* p) { return uint16_t(p[0] | (uint16_t(p[1]) << 8)); }
inline uint32_t get_u32(const uint8_t* p) {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}
inline float get_f32(const uint8_t* p) {
  uint32_t u = get_u32(p);
  float v;
  memcpy(&v, &u, 4);
  return v;
}

// Sequential writer over a caller's buffer (sizes are fixed per frame type, so no bounds here).
struct Writer {
  uint8_t* p;
  uint8_t n;
  explicit Writer(uint8_t* out) : p(out), n(0) {}
  void u8(uint8_t v) { p[n++] = v; }
  void u16(uint16_t v) { put_u16(p + n, v); n += 2; }
  void u32(uint32_t v) { put_u32(p + n, v); n += 4; }
  void i24(int32_t v) { put_i24(p + n, v); n += 3; }
  void f32(float v) { put_f32(p + n, v); n += 4; }
};

}  // namespace rp

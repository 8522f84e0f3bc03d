// HX711 bus: four chips share one SCK line, each has its own DOUT. All four are clocked in one
// 24-bit burst; the pulses after the 24th select the next conversion's input and gain.
#pragma once
#include <stdint.h>

#include "protocol.h"

namespace rp {

const int32_t kHx711Max = 0x7FFFFF;   // clip values of the HX711's 24-bit output
const int32_t kHx711Min = -0x800000;
const uint8_t kDataBits = 24;

// Total SCK pulses per read: 25 = channel A gain 128, 26 = channel B gain 32, 27 = A gain 64.
namespace gain {
enum : uint8_t { kA128 = 25, kB32 = 26, kA64 = 27 };
}

inline int32_t sign_extend24(uint32_t raw) {
  raw &= 0xFFFFFFUL;
  return (raw & 0x800000UL) ? int32_t(raw | 0xFF000000UL) : int32_t(raw);
}

inline bool is_saturated(int32_t count) { return count == kHx711Max || count == kHx711Min; }

// Counts of the four chips from the 24 DOUT snapshots of a burst (bit k = chip k, MSB first).
void decode_burst(const uint8_t snaps[kDataBits], int32_t out[kChannels]);

// The pin interface a board provides (static, so the burst compiles to direct port access):
//   static uint8_t dout();   DOUT levels, bit k = chip k (high = not ready / data bit 1)
//   static void sck_high();  raise SCK. The AVR version also masks interrupts so that no ISR
//                            can stretch the high phase towards the 60 us power-down limit.
//   static void sck_low();   lower SCK (AVR: interrupts back on)
//   static void hold();      wait >= 0.2 us (the HX711's minimum SCK high and low times)
template <class Pins>
struct Hx711Bus {
  // A chip is ready when it holds DOUT low.
  static uint8_t ready_mask() { return uint8_t(~Pins::dout() & 0x0F); }

  // One burst: 24 data pulses, DOUT sampled after each rising edge, then the gain pulses.
  // Returns the desync mask: bit k = chip k held DOUT low during a gain pulse. A chip in step
  // drives DOUT high from the 25th pulse until its next conversion, so a low there means it
  // lost or gained a pulse and the 24 bits just read are not its count (as Klipper's
  // sensor_hx71x checks). Only chips that were ready before the burst are meaningful.
  static uint8_t read(uint8_t snaps[kDataBits], uint8_t pulses = gain::kA128) {
    for (uint8_t i = 0; i < kDataBits; ++i) {
      Pins::sck_high();
      Pins::hold();
      snaps[i] = Pins::dout();
      Pins::sck_low();
      Pins::hold();
    }
    uint8_t low = 0;
    for (uint8_t i = kDataBits; i < pulses; ++i) {
      Pins::sck_high();
      Pins::hold();
      low |= uint8_t(~Pins::dout());
      Pins::sck_low();
      Pins::hold();
    }
    return uint8_t(low & 0x0F);
  }
};

}  // namespace rp

// Four model HX711 chips behind the pin interface Hx711Bus expects, for the host tests.
// Model: DOUT low = ready; on each SCK rising edge a chip that was ready at the first edge
// shifts out its next bit (MSB first); pulse 25 pulls DOUT high and the total pulse count of
// the read (25/26/27) selects the next gain. A chip that is not ready ignores the pulses.
#pragma once
#include <stdint.h>

#include "protocol.h"

struct FakeChip {
  bool present;       // unplugged: the pull-up holds DOUT high
  bool ready;
  uint32_t data;      // 24-bit two's complement
  bool reading;
  uint8_t pulses;     // pulses of the current read
  uint8_t last_read_pulses;
  uint8_t dout;
  bool late;          // misses the first pulse of its next read (a glitch on SCK): one bit behind
};

struct FakeBus {
  static FakeChip chips[rp::kChannels];
  static bool sck;
  static int holds_while_high;     // hold() calls during the current high phase
  static int max_holds_while_high;
  static int rising_edges;

  static void reset() {
    for (uint8_t k = 0; k < rp::kChannels; ++k) {
      chips[k] = FakeChip{true, false, 0, false, 0, 0, 1, false};
    }
    sck = false;
    holds_while_high = max_holds_while_high = rising_edges = 0;
  }
  static void convert(uint8_t k, int32_t count) {  // a new conversion is ready
    FakeChip& c = chips[k];
    if (c.reading) c.last_read_pulses = c.pulses;  // the previous read is over
    c.reading = false;
    c.pulses = 0;
    c.data = uint32_t(count) & 0xFFFFFFu;
    c.ready = true;
    c.dout = 0;
  }
  static void finish_reads() {  // the quiet time after a burst: reads are complete
    for (uint8_t k = 0; k < rp::kChannels; ++k) {
      if (chips[k].reading) chips[k].last_read_pulses = chips[k].pulses;
      chips[k].reading = false;
      chips[k].pulses = 0;
    }
  }

  // The pin interface.
  static uint8_t dout() {
    uint8_t v = 0;
    for (uint8_t k = 0; k < rp::kChannels; ++k) {
      uint8_t level = chips[k].present ? chips[k].dout : 1;
      v |= uint8_t(level << k);
    }
    return v;
  }
  static void sck_high() {
    sck = true;
    ++rising_edges;
    holds_while_high = 0;
    for (uint8_t k = 0; k < rp::kChannels; ++k) {
      FakeChip& c = chips[k];
      if (!c.present) continue;
      if (!c.reading) {
        if (!c.ready) continue;
        c.reading = true;
        c.pulses = 0;
        if (c.late) {  // this edge is lost: every later bit comes one pulse late
          c.late = false;
          continue;
        }
      }
      ++c.pulses;
      if (c.pulses <= 24) c.dout = uint8_t((c.data >> (24 - c.pulses)) & 1u);
      if (c.pulses == 25) {
        c.ready = false;
        c.dout = 1;
      }
    }
  }
  static void sck_low() { sck = false; }
  static void hold() {
    if (sck && ++holds_while_high > max_holds_while_high) max_holds_while_high = holds_while_high;
  }
};

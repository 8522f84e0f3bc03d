// When to read the bus, and what each read means: readiness, the not-ready timeout that marks a
// chip FAULT, saturation, and the per-chip counters and rates that DIAG reports.
#pragma once
#include <stdint.h>

#include "protocol.h"

namespace rp {

struct Sample {
  uint32_t t_us;               // time of the burst
  int32_t counts[kChannels];   // a NOT_READY channel repeats its last count
  uint8_t status[kChannels];   // status:: bits per channel
  uint8_t fresh;               // bit k: chip k was read in this burst
  uint16_t status_word() const;
};

struct ChipCounters {
  uint32_t good;       // samples read since the last reset of diagnostics
  uint32_t saturated;  // of those, at a clip value
  uint32_t faults;     // transitions into FAULT
  uint32_t desyncs;    // reads whose gain pulses found DOUT low (the chip out of step)
};

class Sampler {
 public:
  // period_us: the chips' nominal conversion period; a chip silent for more than
  // fault_periods periods is FAULT (PROTOCOL.md: 4).
  explicit Sampler(uint32_t period_us, uint8_t fault_periods = 4);

  // Power-up: a chip that has not answered two timeouts after this is FAULT.
  void begin(uint32_t now_us);

  // Call with the ready mask (bit k = chip k holds DOUT low). Updates the fault states and
  // returns true when a burst should be read now: every healthy chip is ready, or, with no
  // healthy chip at all, one period has passed (so the host still sees frames with FAULT set).
  bool due(uint32_t now_us, uint8_t ready);

  // Turn a burst into a sample. `ready` is the mask sampled just before the burst; raw holds
  // the decoded counts (ignored for chips that were not ready); `desync` the burst's desync
  // mask (Hx711Bus::read): those chips' samples carry DESYNC and are counted.
  void take(uint32_t t_us, uint8_t ready, const int32_t raw[kChannels], Sample* out, uint8_t desync = 0);

  uint8_t fault_mask() const { return fault_; }
  const ChipCounters& counters(uint8_t chip) const { return counters_[chip]; }
  void reset_counters();

  // Reads per second of each chip since the previous call, in 0.1 Hz (DIAG rate_dhz).
  // Measured between the last read before the previous call and the last read before this one,
  // so a steady 80 Hz chip reports 800 whatever the call phase; 0 for a chip not read.
  void rates_dhz(uint16_t out[kChannels]);

 private:
  uint32_t period_us_;
  uint32_t timeout_us_;
  uint8_t fault_;
  uint32_t last_sample_us_;
  uint32_t last_read_us_[kChannels];
  int32_t last_count_[kChannels];
  ChipCounters counters_[kChannels];
  // rate window
  uint16_t window_reads_[kChannels];
  uint32_t window_start_us_[kChannels];  // last read before the window began
  bool window_started_[kChannels];
};

}  // namespace rp

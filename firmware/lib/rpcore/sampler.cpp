#include "sampler.h"

#include <string.h>

#include "hx711.h"

namespace rp {

uint16_t Sample::status_word() const {
  uint16_t w = 0;
  for (uint8_t k = 0; k < kChannels; ++k) w |= uint16_t(status[k] & 0x0F) << (4 * k);
  return w;
}

Sampler::Sampler(uint32_t period_us, uint8_t fault_periods)
    : period_us_(period_us), timeout_us_(period_us * fault_periods) {
  begin(0);
}

void Sampler::begin(uint32_t now_us) {
  fault_ = 0;
  last_sample_us_ = now_us;
  for (uint8_t k = 0; k < kChannels; ++k) {
    // At power-up an HX711 needs its settling time (4 conversion periods) before the first
    // conversion, so a chip gets one extra timeout before it is called FAULT.
    last_read_us_[k] = now_us + timeout_us_;
    last_count_[k] = 0;
    window_reads_[k] = 0;
    window_started_[k] = false;
  }
  reset_counters();
}

void Sampler::reset_counters() { memset(counters_, 0, sizeof counters_); }

bool Sampler::due(uint32_t now_us, uint8_t ready) {
  for (uint8_t k = 0; k < kChannels; ++k) {
    uint8_t bit = uint8_t(1u << k);
    if (ready & bit) continue;
    // Signed difference: right across the 71-minute wrap of the microsecond clock, and
    // negative during the power-up grace (last_read_us_ then lies in the future).
    if (!(fault_ & bit) && int32_t(now_us - last_read_us_[k]) > int32_t(timeout_us_)) {
      fault_ |= bit;
      ++counters_[k].faults;
    }
  }
  uint8_t healthy = uint8_t(~fault_ & 0x0F);
  if (healthy) return (ready & healthy) == healthy;
  // Every chip is in FAULT: a chip that holds DOUT low again is read at once; otherwise keep
  // sending one frame per period so that the host sees the faults.
  return (ready & 0x0F) != 0 || now_us - last_sample_us_ >= period_us_;
}

void Sampler::take(uint32_t t_us, uint8_t ready, const int32_t raw[kChannels], Sample* out, uint8_t desync) {
  out->t_us = t_us;
  out->fresh = uint8_t(ready & 0x0F);
  last_sample_us_ = t_us;
  for (uint8_t k = 0; k < kChannels; ++k) {
    uint8_t bit = uint8_t(1u << k);
    uint8_t st = 0;
    if (ready & bit) {
      // A chip that answers again leaves FAULT: its data is a real conversion.
      fault_ &= uint8_t(~bit);
      last_count_[k] = raw[k];
      last_read_us_[k] = t_us;
      ++counters_[k].good;
      if (is_saturated(raw[k])) {
        st |= status::kSaturated;
        ++counters_[k].saturated;
      }
      if (desync & bit) {
        st |= status::kDesync;
        ++counters_[k].desyncs;
      }
      if (!window_started_[k]) {
        window_started_[k] = true;
        window_start_us_[k] = t_us;
      } else {
        ++window_reads_[k];
      }
    } else {
      st |= status::kNotReady;
      if (fault_ & bit) st |= status::kFault;
    }
    out->counts[k] = last_count_[k];
    out->status[k] = st;
  }
}

void Sampler::rates_dhz(uint16_t out[kChannels]) {
  for (uint8_t k = 0; k < kChannels; ++k) {
    out[k] = 0;
    if (window_started_[k] && window_reads_[k] > 0) {
      uint32_t span = last_read_us_[k] - window_start_us_[k];
      if (span > 0) {
        float dhz = float(window_reads_[k]) * 1e7f / float(span);
        out[k] = dhz >= 65535.0f ? 65535u : uint16_t(dhz + 0.5f);
      }
    }
    // A chip silent for the whole window reports 0 and restarts its window at its next read,
    // so that the silence does not drag down the next rate.
    if (window_reads_[k] == 0) window_started_[k] = false;
    window_reads_[k] = 0;
    window_start_us_[k] = last_read_us_[k];
  }
}

}  // namespace rp

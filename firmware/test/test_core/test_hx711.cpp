// HX711 bus logic against model chips: bit order, sign extension, gain pulses, readiness,
// the not-ready timeout (FAULT), saturation and the per-chip rates.
#include "check.h"
#include "fake_hx711.h"
#include "hx711.h"
#include "sampler.h"

FakeChip FakeBus::chips[rp::kChannels];
bool FakeBus::sck;
int FakeBus::holds_while_high;
int FakeBus::max_holds_while_high;
int FakeBus::rising_edges;

namespace {

typedef rp::Hx711Bus<FakeBus> Bus;

void read_counts(int32_t out[4], uint8_t pulses = rp::gain::kA128) {
  uint8_t snaps[24];
  Bus::read(snaps, pulses);
  FakeBus::finish_reads();
  rp::decode_burst(snaps, out);
}

}  // namespace

TEST(sign_extension) {
  CHECK_EQ(rp::sign_extend24(0x7FFFFF), 8388607);
  CHECK_EQ(rp::sign_extend24(0x800000), -8388608);
  CHECK_EQ(rp::sign_extend24(0xFFFFFF), -1);
  CHECK_EQ(rp::sign_extend24(0x000001), 1);
  CHECK_EQ(rp::sign_extend24(0xFF123456), 0x123456);  // bits above 24 are ignored
}

TEST(burst_reads_four_chips_msb_first) {
  FakeBus::reset();
  const int32_t want[4] = {8388607, -8388608, -1, 0x123456};
  for (uint8_t k = 0; k < 4; ++k) FakeBus::convert(k, want[k]);
  CHECK_EQ(Bus::ready_mask(), 0x0F);
  int32_t got[4];
  read_counts(got);
  for (int k = 0; k < 4; ++k) CHECK_EQ(got[k], want[k]);
  CHECK_EQ(Bus::ready_mask(), 0x00);  // DOUT high after the 25th pulse
  CHECK_EQ(FakeBus::rising_edges, 25);
  for (int k = 0; k < 4; ++k) CHECK_EQ(FakeBus::chips[k].last_read_pulses, 25);  // gain 128
  CHECK_EQ(FakeBus::max_holds_while_high, 1);  // one short hold per high phase
}

TEST(gain_pulses_select_input) {
  FakeBus::reset();
  for (uint8_t k = 0; k < 4; ++k) FakeBus::convert(k, -12345);
  int32_t got[4];
  read_counts(got, rp::gain::kA64);
  CHECK_EQ(got[2], -12345);
  for (int k = 0; k < 4; ++k) CHECK_EQ(FakeBus::chips[k].last_read_pulses, 27);
  for (uint8_t k = 0; k < 4; ++k) FakeBus::convert(k, 5);
  read_counts(got, rp::gain::kB32);
  for (int k = 0; k < 4; ++k) CHECK_EQ(FakeBus::chips[k].last_read_pulses, 26);
}

TEST(a_chip_out_of_step_is_caught_in_the_gain_pulses) {
  FakeBus::reset();
  for (uint8_t k = 0; k < 4; ++k) FakeBus::convert(k, 0x123456);  // LSB 0: low on the 25th pulse
  FakeBus::chips[2].late = true;
  uint8_t snaps[24];
  CHECK_EQ(Bus::read(snaps, rp::gain::kA128), 0x04);  // only chip 3 held DOUT low
  FakeBus::finish_reads();
  int32_t got[4];
  rp::decode_burst(snaps, got);
  CHECK_EQ(got[0], 0x123456);
  CHECK(got[2] != 0x123456);  // its 24 bits were shifted: the count is not the conversion
  for (uint8_t k = 0; k < 4; ++k) FakeBus::convert(k, 77);
  CHECK_EQ(Bus::read(snaps, rp::gain::kA64), 0x00);  // in step again: every chip high, 3 pulses
}

TEST(not_ready_chip_ignores_the_burst) {
  FakeBus::reset();
  FakeBus::convert(0, 100);
  FakeBus::convert(1, 200);
  FakeBus::convert(3, 400);
  CHECK_EQ(Bus::ready_mask(), 0x0B);
  int32_t got[4];
  read_counts(got);
  CHECK_EQ(got[0], 100);
  CHECK_EQ(got[3], 400);
  CHECK_EQ(got[2], -1);  // DOUT stayed high: all ones, which the sampler discards
  CHECK_EQ(FakeBus::chips[2].last_read_pulses, 0);
  FakeBus::convert(2, 300);  // its later conversion is intact
  FakeBus::convert(0, 1);
  FakeBus::convert(1, 1);
  FakeBus::convert(3, 1);
  read_counts(got);
  CHECK_EQ(got[2], 300);
}

TEST(sampler_waits_for_every_healthy_chip) {
  rp::Sampler s(12500);
  s.begin(0);
  CHECK(!s.due(1000, 0x07));
  CHECK(s.due(1000, 0x0F));
  const int32_t raw[4] = {1, 2, 3, 4};
  rp::Sample out;
  s.take(1000, 0x0F, raw, &out);
  CHECK_EQ(out.status_word(), 0);
  CHECK_EQ(out.fresh, 0x0F);
  CHECK_EQ(out.counts[3], 4);
  CHECK_EQ(s.counters(3).good, 1);
}

TEST(timeout_sets_fault_and_recovery_clears_it) {
  rp::Sampler s(12500);  // 80 Hz: timeout 4 periods = 50 ms
  s.begin(0);
  const int32_t raw[4] = {10, 20, 30, 40};
  rp::Sample out;
  s.take(0, 0x0F, raw, &out);
  // Chip 2 stops answering; the others keep converting.
  CHECK(!s.due(49000, 0x0B));
  CHECK_EQ(s.fault_mask(), 0);
  CHECK(s.due(50001, 0x0B));  // past the timeout: chip 2 is FAULT, the others are read
  CHECK_EQ(s.fault_mask(), 0x04);
  CHECK_EQ(s.counters(2).faults, 1);
  const int32_t raw2[4] = {11, 21, -1, 41};
  s.take(50001, 0x0B, raw2, &out);
  CHECK_EQ(out.status[2], rp::status::kNotReady | rp::status::kFault);
  CHECK_EQ(out.counts[2], 30);  // repeats its last count
  CHECK_EQ(out.counts[1], 21);
  CHECK_EQ(out.status[1], 0);
  CHECK_EQ(out.status_word(), (rp::status::kNotReady | rp::status::kFault) << 8);
  // While faulted, the others alone decide when to sample.
  CHECK(s.due(62500, 0x0B));
  CHECK_EQ(s.counters(2).faults, 1);  // one event, not one per sample
  // It answers again: read with the others, FAULT cleared.
  CHECK(s.due(75000, 0x0F));
  const int32_t raw3[4] = {12, 22, 33, 42};
  s.take(75000, 0x0F, raw3, &out);
  CHECK_EQ(s.fault_mask(), 0);
  CHECK_EQ(out.status[2], 0);
  CHECK_EQ(out.counts[2], 33);
  // A second outage is a second event.
  CHECK(s.due(125001, 0x0B));
  CHECK_EQ(s.counters(2).faults, 2);
}

TEST(all_chips_dead_still_gives_frames) {
  rp::Sampler s(12500);
  s.begin(0);
  CHECK(!s.due(100000, 0x00));  // power-up grace: settling time plus one timeout
  CHECK(s.due(100001, 0x00));   // every chip FAULT: one frame per period
  CHECK_EQ(s.fault_mask(), 0x0F);
  const int32_t raw[4] = {0, 0, 0, 0};
  rp::Sample out;
  s.take(100001, 0x00, raw, &out);
  CHECK_EQ(out.status_word(), 0x5555);
  CHECK(!s.due(110000, 0x00));
  CHECK(s.due(112501, 0x00));
}

TEST(settling_chips_are_not_faults) {
  rp::Sampler s(12500);
  s.begin(1000);
  CHECK(!s.due(95000, 0x07));  // chip 4 still settling after power-up (4 periods + phase)
  CHECK_EQ(s.fault_mask(), 0);
  CHECK(s.due(96000, 0x0F));
  CHECK_EQ(s.counters(3).faults, 0);
}

TEST(timeout_survives_clock_wrap) {
  rp::Sampler s(12500);
  uint32_t t0 = 0xFFFFFFFFu - 20000;
  s.begin(t0);
  const int32_t raw[4] = {0, 0, 0, 0};
  rp::Sample out;
  s.take(t0, 0x0F, raw, &out);
  CHECK(!s.due(t0 + 40000, 0x07));  // wrapped past zero, 40 ms later
  CHECK_EQ(s.fault_mask(), 0);
  CHECK(s.due(t0 + 60000, 0x07));
  CHECK_EQ(s.fault_mask(), 0x08);
}

TEST(saturation_sets_bit_and_counts) {
  rp::Sampler s(12500);
  s.begin(0);
  const int32_t raw[4] = {rp::kHx711Max, rp::kHx711Min, rp::kHx711Max - 1, 0};
  rp::Sample out;
  s.take(100, 0x0F, raw, &out);
  CHECK_EQ(out.status[0], rp::status::kSaturated);
  CHECK_EQ(out.status[1], rp::status::kSaturated);
  CHECK_EQ(out.status[2], 0);
  CHECK_EQ(s.counters(0).saturated, 1);
  CHECK_EQ(s.counters(2).saturated, 0);
  s.reset_counters();
  CHECK_EQ(s.counters(0).saturated, 0);
  CHECK_EQ(s.counters(0).good, 0);
}

TEST(desync_sets_bit_and_counts) {
  rp::Sampler s(12500);
  s.begin(0);
  const int32_t raw[4] = {10, 20, 30, 40};
  rp::Sample out;
  s.take(100, 0x0B, raw, &out, 0x0C);  // chip 3 not ready: its desync bit means nothing
  CHECK_EQ(out.status[3], rp::status::kDesync);
  CHECK_EQ(out.status[2], rp::status::kNotReady);
  CHECK_EQ(out.status[0], 0);
  CHECK_EQ(out.status_word(), 0x8100);
  CHECK_EQ(s.counters(3).desyncs, 1);
  CHECK_EQ(s.counters(2).desyncs, 0);
  CHECK_EQ(s.counters(3).good, 1);  // still read: the host decides what a suspect count is worth
  s.reset_counters();
  CHECK_EQ(s.counters(3).desyncs, 0);
}

TEST(rates_in_decihertz) {
  rp::Sampler s(12500);
  s.begin(0);
  const int32_t raw[4] = {0, 0, 0, 0};
  rp::Sample out;
  uint16_t r[4];
  uint32_t t = 3000;
  for (int i = 0; i < 81; ++i, t += 12500) s.take(t, (i % 2) ? 0x0F : 0x07, raw, &out);
  s.rates_dhz(r);
  CHECK_EQ(r[0], 800);
  CHECK_EQ(r[3], 400);  // read every other burst: 40.0 Hz
  // 12484 us periods: 80.1 Hz.
  for (int i = 0; i < 80; ++i, t += 12484) s.take(t, 0x0F, raw, &out);
  s.rates_dhz(r);
  CHECK_EQ(r[0], 801);
  // A chip not read at all reports 0, and its silence does not drag the next window down.
  for (int i = 0; i < 80; ++i, t += 12500) s.take(t, 0x07, raw, &out);
  s.rates_dhz(r);
  CHECK_EQ(r[3], 0);
  CHECK_EQ(r[0], 800);
  for (int i = 0; i < 80; ++i, t += 12500) s.take(t, 0x0F, raw, &out);
  s.rates_dhz(r);
  CHECK_EQ(r[3], 800);
}

// The calibration store with blank, corrupt and failing EEPROM, and the on-board total.
#include <math.h>
#include <string.h>

#include "bytes.h"
#include "calibration.h"
#include "check.h"
#include "crc16.h"
#include "fake_eeprom.h"

namespace {

const uint16_t kBase = 16;

rp::Calibration sample_cal() {
  rp::Calibration c;
  const int32_t off[4] = {8300, -12100, 5400, -2700};
  const float sc[4] = {2180.0f, 2240.0f, 2205.0f, -2195.5f};
  for (int k = 0; k < 4; ++k) {
    c.offsets[k] = off[k];
    c.scales[k] = sc[k];
  }
  return c;
}

bool same(const rp::Calibration& a, const rp::Calibration& b) {
  return memcmp(a.offsets, b.offsets, sizeof a.offsets) == 0 && memcmp(a.scales, b.scales, sizeof a.scales) == 0;
}

// Run a save to its end; returns the final state and how many polls it took.
rp::CalStore::SaveState run_save(rp::CalStore& store, int* polls) {
  *polls = 0;
  rp::CalStore::SaveState s;
  do {
    s = store.poll();
    ++*polls;
  } while (s == rp::CalStore::kWriting && *polls < 10000);
  return s;
}

int32_t total(const int32_t counts[4], const uint8_t status[4], const rp::Calibration& cal) {
  float factors[4];
  rp::mn_per_count(cal, factors);
  return rp::calibrated_total_mn(counts, status, cal, factors);
}

}  // namespace

TEST(blank_eeprom_loads_as_blank_and_keeps_defaults) {
  FakeEeprom ee;
  rp::CalStore store(ee, kBase);
  rp::Calibration c;
  rp::calibration_defaults(&c);
  CHECK_EQ(store.load(&c), rp::cal_status::kBlank);
  CHECK_EQ(c.offsets[0], 0);
  CHECK(c.scales[3] == 1.0f);
}

TEST(save_is_non_blocking_and_round_trips) {
  FakeEeprom ee;
  rp::CalStore store(ee, kBase);
  rp::Calibration c = sample_cal();
  CHECK(store.begin_save(c));
  CHECK(store.busy());
  CHECK(!store.begin_save(c));  // one save at a time
  int polls;
  CHECK_EQ(run_save(store, &polls), rp::CalStore::kDone);
  CHECK(!ee.write_while_busy);
  uint8_t rec[rp::kCalRecordSize];
  rp::encode_cal_record(c, rec);
  int differing = 0;  // cells already 0xFF are not rewritten
  for (int i = 0; i < rp::kCalRecordSize; ++i) differing += rec[i] != 0xFF;
  CHECK_EQ(ee.writes, differing);
  CHECK(polls > differing);  // it waited for the EEPROM between bytes
  CHECK_EQ(store.poll(), rp::CalStore::kIdle);
  rp::Calibration back;
  rp::calibration_defaults(&back);
  CHECK_EQ(store.load(&back), rp::cal_status::kLoaded);
  CHECK(same(back, c));
  // The record sits where it was told to.
  CHECK_EQ(ee.mem[kBase], rp::kCalMagic);
  CHECK_EQ(ee.mem[kBase - 1], 0xFF);
  CHECK_EQ(ee.mem[kBase + rp::kCalRecordSize], 0xFF);
}

TEST(saving_the_same_values_writes_nothing) {
  FakeEeprom ee;
  rp::CalStore store(ee, kBase);
  rp::Calibration c = sample_cal();
  int polls;
  store.begin_save(c);
  run_save(store, &polls);
  int before = ee.writes;
  c.offsets[2] += 1;  // one changed field: only its bytes and the CRC are rewritten
  store.begin_save(c);
  CHECK_EQ(run_save(store, &polls), rp::CalStore::kDone);
  CHECK(ee.writes - before <= 1 + 2);
  CHECK(ee.writes - before >= 1);
}

TEST(every_corrupted_bit_is_detected) {
  FakeEeprom ee;
  rp::CalStore store(ee, kBase);
  rp::Calibration c = sample_cal();
  int polls;
  store.begin_save(c);
  run_save(store, &polls);
  for (int i = 0; i < rp::kCalRecordSize; ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      ee.mem[kBase + i] ^= uint8_t(1u << bit);
      rp::Calibration got = sample_cal();
      got.offsets[0] = 42;
      CHECK_EQ(store.load(&got), rp::cal_status::kCorrupt);
      CHECK_EQ(got.offsets[0], 42);  // untouched on failure
      ee.mem[kBase + i] ^= uint8_t(1u << bit);
    }
  }
  rp::Calibration got;
  CHECK_EQ(store.load(&got), rp::cal_status::kLoaded);
}

TEST(other_layout_or_bad_scale_is_corrupt_even_with_a_good_crc) {
  uint8_t rec[rp::kCalRecordSize];
  rp::Calibration c = sample_cal();
  rp::encode_cal_record(c, rec);
  rec[1] = 2;  // a future layout
  rp::put_u16(rec + rp::kCalRecordSize - 2, rp::crc16(rec, rp::kCalRecordSize - 2));
  rp::Calibration got;
  CHECK_EQ(rp::decode_cal_record(rec, &got), rp::cal_status::kCorrupt);

  c.scales[1] = 0.0f;  // would divide by zero
  rp::encode_cal_record(c, rec);
  CHECK_EQ(rp::decode_cal_record(rec, &got), rp::cal_status::kCorrupt);
  c.scales[1] = NAN;
  rp::encode_cal_record(c, rec);
  CHECK_EQ(rp::decode_cal_record(rec, &got), rp::cal_status::kCorrupt);

  memset(rec, 0x00, sizeof rec);  // erased to zeros: not blank, not valid
  CHECK_EQ(rp::decode_cal_record(rec, &got), rp::cal_status::kCorrupt);
}

TEST(a_cell_that_does_not_take_the_write_fails_the_verify) {
  FakeEeprom ee;
  ee.stuck_addr = kBase + 5;
  rp::CalStore store(ee, kBase);
  CHECK(store.begin_save(sample_cal()));
  int polls;
  CHECK_EQ(run_save(store, &polls), rp::CalStore::kFailed);
  CHECK(!store.busy());
  rp::Calibration got;
  CHECK(store.load(&got) != rp::cal_status::kLoaded);
  CHECK(store.begin_save(sample_cal()));  // the store is usable again
}

TEST(total_in_millinewtons) {
  rp::Calibration c = sample_cal();
  c.scales[3] = 2195.5f;
  const uint8_t ok[4] = {0, 0, 0, 0};
  // 10 N on each cell.
  int32_t counts[4];
  for (int k = 0; k < 4; ++k) counts[k] = c.offsets[k] + int32_t(lroundf(10.0f * c.scales[k]));
  int32_t t = total(counts, ok, c);
  CHECK(t >= 39995 && t <= 40005);
  // A FAULT channel is left out; NOT_READY alone is not.
  const uint8_t fault1[4] = {0, rp::status::kNotReady | rp::status::kFault, 0, 0};
  t = total(counts, fault1, c);
  CHECK(t >= 29995 && t <= 30005);
  const uint8_t nr1[4] = {0, rp::status::kNotReady, 0, 0};
  CHECK(total(counts, nr1, c) >= 39995);
  // Exact rounding on a scale of 1 (the boot default).
  rp::Calibration unit;
  rp::calibration_defaults(&unit);
  const int32_t small[4] = {1, -2, 3, 0};
  CHECK_EQ(total(small, ok, unit), 2000);
  // Clamped to int32 rather than wrapping.
  const int32_t big[4] = {8388607, 8388607, 8388607, 8388607};
  CHECK_EQ(total(big, ok, unit), 2147483647LL);
  const int32_t neg[4] = {-8388608, -8388608, -8388608, -8388608};
  CHECK_EQ(total(neg, ok, unit), -2147483648LL);
}

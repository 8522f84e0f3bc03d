#include "calibration.h"

#include <math.h>
#include <string.h>

#include "bytes.h"
#include "crc16.h"

namespace rp {

void calibration_defaults(Calibration* cal) {
  for (uint8_t k = 0; k < kChannels; ++k) {
    cal->offsets[k] = 0;
    cal->scales[k] = 1.0f;
  }
}

void mn_per_count(const Calibration& cal, float out[kChannels]) {
  for (uint8_t k = 0; k < kChannels; ++k) out[k] = 1000.0f / cal.scales[k];
}

int32_t calibrated_total_mn(const int32_t counts[kChannels], const uint8_t status[kChannels],
                            const Calibration& cal, const float factors[kChannels]) {
  float total = 0.0f;
  for (uint8_t k = 0; k < kChannels; ++k) {
    if (status[k] & status::kFault) continue;
    total += float(counts[k] - cal.offsets[k]) * factors[k];
  }
  // 2147483520 is the largest float below 2^31. (Literals, not INT32_MAX: avr-libc hides the
  // limit macros from C++.)
  if (total != total) return 0;
  if (total >= 2147483520.0f) return 2147483647L;
  if (total <= -2147483648.0f) return -2147483647L - 1;
  return int32_t(lroundf(total));
}

void encode_cal_record(const Calibration& cal, uint8_t out[kCalRecordSize]) {
  out[0] = kCalMagic;
  out[1] = kCalLayoutVersion;
  for (uint8_t k = 0; k < kChannels; ++k) {
    put_u32(out + 2 + 4 * k, uint32_t(cal.offsets[k]));
    put_f32(out + 18 + 4 * k, cal.scales[k]);
  }
  put_u16(out + kCalRecordSize - 2, crc16(out, kCalRecordSize - 2));
}

uint8_t decode_cal_record(const uint8_t rec[kCalRecordSize], Calibration* out) {
  bool blank = true;
  for (uint8_t i = 0; i < kCalRecordSize; ++i) blank = blank && rec[i] == 0xFF;
  if (blank) return cal_status::kBlank;
  if (rec[0] != kCalMagic || rec[1] != kCalLayoutVersion) return cal_status::kCorrupt;
  if (crc16(rec, kCalRecordSize - 2) != get_u16(rec + kCalRecordSize - 2)) return cal_status::kCorrupt;
  Calibration cal;
  for (uint8_t k = 0; k < kChannels; ++k) {
    cal.offsets[k] = int32_t(get_u32(rec + 2 + 4 * k));
    cal.scales[k] = get_f32(rec + 18 + 4 * k);
    float a = fabsf(cal.scales[k]);
    // A record with a good CRC but an impossible scale was written by other firmware.
    if (!(a >= kScaleMinAbs && a <= kScaleMaxAbs)) return cal_status::kCorrupt;
  }
  *out = cal;
  return cal_status::kLoaded;
}

uint8_t CalStore::load(Calibration* out) {
  uint8_t rec[kCalRecordSize];
  for (uint8_t i = 0; i < kCalRecordSize; ++i) rec[i] = ee_.read(uint16_t(base_ + i));
  return decode_cal_record(rec, out);
}

bool CalStore::begin_save(const Calibration& cal) {
  if (state_ == kWriting) return false;
  encode_cal_record(cal, record_);
  pos_ = 0;
  state_ = kWriting;
  return true;
}

CalStore::SaveState CalStore::poll(uint8_t max_bytes) {
  if (state_ != kWriting) return kIdle;
  for (uint8_t budget = max_bytes; budget > 0 && pos_ < kCalRecordSize; --budget) {
    if (!ee_.ready()) return kWriting;
    uint16_t addr = uint16_t(base_ + pos_);
    if (ee_.read(addr) != record_[pos_]) ee_.write(addr, record_[pos_]);  // spare unchanged cells
    ++pos_;
  }
  if (pos_ < kCalRecordSize || !ee_.ready()) return kWriting;
  for (uint8_t i = 0; i < kCalRecordSize; ++i) {
    if (ee_.read(uint16_t(base_ + i)) != record_[i]) {
      state_ = kIdle;
      return kFailed;
    }
  }
  state_ = kIdle;
  return kDone;
}

}  // namespace rp

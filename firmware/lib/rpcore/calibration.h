// Calibration (tare offsets and scales), the on-board total, and the EEPROM record that keeps
// them across power cycles.
#pragma once
#include <stdint.h>

#include "protocol.h"

namespace rp {

struct Calibration {
  int32_t offsets[kChannels];  // tare offsets, counts
  float scales[kChannels];     // counts per newton
};

void calibration_defaults(Calibration* cal);  // offsets 0, scales 1.0 (PROTOCOL.md "Boot")

// 1000 / scale per channel, worked out once per calibration change: the per-sample total then
// costs four multiplications instead of four float divisions (~100 us on the ATmega328P).
void mn_per_count(const Calibration& cal, float out[kChannels]);

// total_mn = round(1000 * sum (count - offset) / scale) over channels without FAULT, clamped
// to the int32 range; factors from mn_per_count(). Float arithmetic (avr-gcc's double is 32-bit).
int32_t calibrated_total_mn(const int32_t counts[kChannels], const uint8_t status[kChannels],
                            const Calibration& cal, const float factors[kChannels]);

// The EEPROM a calibration store writes to. write() only starts a byte write; ready() is false
// until it has finished (3.3 ms per byte on the ATmega328P), so a save never blocks the loop.
class Eeprom {
 public:
  virtual bool ready() = 0;
  virtual uint8_t read(uint16_t addr) = 0;
  virtual void write(uint16_t addr, uint8_t value) = 0;

 protected:
  ~Eeprom() {}
};

// Record layout: magic 'R', layout version, 4 x i32 offsets, 4 x f32 scales, CRC-16 (LE) over
// the preceding bytes.
const uint8_t kCalMagic = 0x52;
const uint8_t kCalLayoutVersion = 1;
const uint8_t kCalRecordSize = 2 + 16 + 16 + 2;

class CalStore {
 public:
  enum SaveState : uint8_t { kIdle, kWriting, kDone, kFailed };

  CalStore(Eeprom& eeprom, uint16_t base_addr) : ee_(eeprom), base_(base_addr), state_(kIdle), pos_(0) {}

  // Read the record: returns cal_status::kLoaded (and fills *out), kBlank (every byte 0xFF)
  // or kCorrupt (magic, layout version, CRC or a scale out of range); *out is untouched then.
  uint8_t load(Calibration* out);

  // Start writing `cal`; false if a save is already running.
  bool begin_save(const Calibration& cal);

  // Advance a running save by the bytes the EEPROM can take now (at most max_bytes), then
  // verify it. Returns kWriting while busy, then kDone or kFailed once, kIdle when no save runs.
  SaveState poll(uint8_t max_bytes = 4);

  bool busy() const { return state_ == kWriting; }

 private:
  Eeprom& ee_;
  uint16_t base_;
  SaveState state_;
  uint8_t pos_;
  uint8_t record_[kCalRecordSize];
};

// Serialise / check a record (exposed for the tests).
void encode_cal_record(const Calibration& cal, uint8_t out[kCalRecordSize]);
uint8_t decode_cal_record(const uint8_t rec[kCalRecordSize], Calibration* out);

}  // namespace rp

// The ATmega328P's EEPROM behind the core's Eeprom interface (avr-libc routines).
#pragma once
#include <avr/eeprom.h>

#include "calibration.h"

class AvrEeprom : public rp::Eeprom {
 public:
  bool ready() override { return eeprom_is_ready(); }
  uint8_t read(uint16_t addr) override { return eeprom_read_byte(reinterpret_cast<const uint8_t*>(addr)); }
  // Called only when ready(): avr-libc then starts the write and returns at once.
  void write(uint16_t addr, uint8_t value) override { eeprom_write_byte(reinterpret_cast<uint8_t*>(addr), value); }
};

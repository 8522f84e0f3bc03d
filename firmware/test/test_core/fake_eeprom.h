// An ATmega328P-like EEPROM for the tests: 1 KB of 0xFF, each write keeps it busy for a few
// polls (the real part takes 3.3 ms), and cells can be made to fail.
#pragma once
#include <string.h>

#include "calibration.h"

class FakeEeprom : public rp::Eeprom {
 public:
  uint8_t mem[1024];
  int busy_polls;       // ready() returns false this many more times
  int write_latency;    // polls a write keeps the EEPROM busy
  int writes;
  int stuck_addr;       // a worn-out cell that ignores writes (-1: none)
  bool write_while_busy;  // set if anyone wrote before ready(): a driver bug

  FakeEeprom() : busy_polls(0), write_latency(3), writes(0), stuck_addr(-1), write_while_busy(false) {
    memset(mem, 0xFF, sizeof mem);
  }
  bool ready() override {
    if (busy_polls > 0) {
      --busy_polls;
      return false;
    }
    return true;
  }
  uint8_t read(uint16_t addr) override { return mem[addr % sizeof mem]; }
  void write(uint16_t addr, uint8_t v) override {
    if (busy_polls > 0) write_while_busy = true;
    ++writes;
    if (int(addr) != stuck_addr) mem[addr % sizeof mem] = v;
    busy_polls = write_latency;
  }
};

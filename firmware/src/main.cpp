// Robopatient force-plate firmware: four HX711 load-cell ADCs -> framed samples over USB serial
// (firmware/PROTOCOL.md). The behaviour lives in lib/rpcore (tested on the host); this file
// wires it to the ATmega328P: pins, UART, EEPROM, clock, watchdog and idle sleep.
#include <Arduino.h>
#include <avr/eeprom.h>
#include <avr/sleep.h>
#include <avr/wdt.h>

#include "avr_eeprom.h"
#include "board.h"
#include "hx711.h"
#include "pins.h"
#include "uart.h"

#ifndef RP_HX711_RATE_HZ
#define RP_HX711_RATE_HZ 80  // HX711 RATE pin high; 10 with RATE low
#endif

namespace {

const uint8_t kFwVersion[3] = {1, 0, 0};
// EEPROM map: board id (u32) at 0, calibration record at 16.
const uint16_t kBoardIdAddr = 0;
const uint16_t kCalAddr = 16;

typedef rp::Hx711Bus<AvrPins> Bus;

AvrEeprom g_eeprom;
const rp::BoardConfig kConfig = {{kFwVersion[0], kFwVersion[1], kFwVersion[2]}, RP_HX711_RATE_HZ,
                                 1000000UL, kCalAddr};
rp::Board g_board(uart::tx(), g_eeprom, kConfig);

}  // namespace

// MCUSR holds the reset cause; it must be read and cleared before anything else, and the
// watchdog switched off, or a watchdog reset would keep firing during start-up.
uint8_t g_reset_cause __attribute__((section(".noinit")));
extern "C" void capture_reset_cause() __attribute__((naked, used, section(".init3")));
extern "C" void capture_reset_cause() {
  g_reset_cause = MCUSR;
  MCUSR = 0;
  wdt_disable();
}

// Set by any DOUT edge. The ISR runs as soon as the edge comes, often while the loop is busy,
// so the flag (not a pending interrupt) is what tells idle() that a chip may have become ready.
volatile uint8_t g_dout_edge;
ISR(PCINT2_vect) { g_dout_edge = 1; }

namespace {

// A board id that tells boards apart: made once from ADC noise (floating inputs, temperature
// sensor) and the timer, then kept in EEPROM.
uint32_t board_id() {
  uint32_t id = eeprom_read_dword(reinterpret_cast<const uint32_t*>(kBoardIdAddr));
  if (id != 0xFFFFFFFFUL && id != 0) return id;
  uint32_t h = 2166136261UL;  // FNV-1a
  ADCSRA = _BV(ADEN) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);
  for (uint8_t i = 0; i < 64; ++i) {
    ADMUX = _BV(REFS0) | ((i & 1) ? 8 : (i >> 1) & 7);  // channel 8: temperature sensor
    ADCSRA |= _BV(ADSC);
    while (ADCSRA & _BV(ADSC)) {
    }
    uint8_t bytes[3] = {ADCL, ADCH, uint8_t(TCNT0)};
    for (uint8_t j = 0; j < 3; ++j) h = (h ^ bytes[j]) * 16777619UL;
  }
  ADCSRA = 0;
  if (h == 0 || h == 0xFFFFFFFFUL) h = 1;
  eeprom_write_dword(reinterpret_cast<uint32_t*>(kBoardIdAddr), h);  // once per board, ~14 ms
  return h;
}

void idle() {
  set_sleep_mode(SLEEP_MODE_IDLE);
  cli();
  // Sleep unless a DOUT line changed since the loop read them, or received bytes wait (and can
  // be answered). Any interrupt wakes: a DOUT edge, a received byte, the UART wanting its next
  // byte, the millis timer (1.024 ms). With interrupts off during the checks, nothing can slip
  // in between them and the sleep (the instruction after sei always runs).
  if (!g_dout_edge && (uart::rx_empty() || !g_board.rx_ready())) {
    sleep_enable();
    sei();
    sleep_cpu();
    sleep_disable();
  }
  sei();
}

}  // namespace

void setup() {
  AvrPins::begin();
  uart::begin();
  uint32_t id = board_id();
  g_board.begin(micros(), g_reset_cause, id);
  uart::kick();
  wdt_enable(WDTO_250MS);  // a hung loop resets the board within 250 ms
}

void loop() {
  wdt_reset();
  uint32_t t0 = micros();
  g_dout_edge = 0;
  uint8_t ready = Bus::ready_mask();
  if (g_board.sample_due(t0, ready)) {
    uint32_t t = micros();
    uint8_t snaps[rp::kDataBits];
    PCICR &= uint8_t(~_BV(PCIE2));  // the burst's own DOUT edges are not news: no ISR per bit
    uint8_t desync = Bus::read(snaps);
    PCIFR = _BV(PCIF2);
    PCICR |= _BV(PCIE2);
    int32_t raw[rp::kChannels];
    rp::decode_burst(snaps, raw);
    g_board.on_burst(t, ready, raw, uint8_t(desync & ready));
  }
  uint8_t b;
  while (g_board.rx_ready() && uart::read(&b)) g_board.on_rx_byte(b, micros());
  g_board.poll(micros(), uart::lost());
  uart::kick();
  g_board.note_loop_us(micros() - t0);
  idle();
}

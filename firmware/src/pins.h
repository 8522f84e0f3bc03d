// Pin map (hardware/README.md): the four HX711 DOUT lines on D2..D5 = PD2..PD5 and the shared
// SCK on D6 = PD6, all on port D, so one PIND read samples all four chips at once. The same pins
// on the Nano and the Uno (both ATmega328P).
#pragma once
#include <avr/interrupt.h>
#include <avr/io.h>
#include <stdint.h>

struct AvrPins {
  static const uint8_t kDoutShift = 2;          // chip k on PD(2 + k)
  static const uint8_t kDoutMask = 0x0F << kDoutShift;
  static const uint8_t kSck = _BV(PD6);

  static void begin() {
    PORTD &= uint8_t(~kSck);  // SCK low first: high for > 60 us powers the chips down
    DDRD |= kSck;
    DDRD &= uint8_t(~kDoutMask);
    PORTD |= kDoutMask;       // pull-ups: an unplugged chip reads "not ready", never "ready"
    PCMSK2 |= kDoutMask;      // a DOUT edge wakes the CPU from idle (see the PCINT2 ISR)
    PCICR |= _BV(PCIE2);
  }

  static inline uint8_t dout() { return uint8_t((PIND >> kDoutShift) & 0x0F); }
  // Interrupts stay off while SCK is high: an ISR in the high phase could otherwise stretch
  // it towards the HX711's 60 us power-down limit. The burst runs from the main loop, with
  // interrupts on, so sck_low() may switch them back on unconditionally.
  static inline void sck_high() {
    cli();
    PORTD |= kSck;
  }
  static inline void sck_low() {
    PORTD &= uint8_t(~kSck);
    sei();
  }
  static inline void hold() { __builtin_avr_delay_cycles(4); }  // 0.25 us >= the 0.2 us minimum
};

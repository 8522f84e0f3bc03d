#include "uart.h"

#include <avr/interrupt.h>
#include <avr/io.h>

namespace {

rp::TxQueue g_tx;
rp::ByteQueue<64> g_rx;  // commands are at most 16 bytes; the main loop empties it each pass
volatile uint16_t g_lost;

}  // namespace

namespace uart {

void begin() {
  // 16 MHz / (8 * (3 + 1)) = 500 000 baud exactly (U2X).
  UCSR0A = _BV(U2X0);
  UBRR0H = 0;
  UBRR0L = 3;
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

rp::TxQueue& tx() { return g_tx; }

void kick() {
  if (!g_tx.empty()) UCSR0B |= _BV(UDRIE0);
}

bool read(uint8_t* b) { return g_rx.pop(b); }

bool rx_empty() { return g_rx.empty(); }

uint16_t lost() {
  uint8_t s = SREG;
  cli();
  uint16_t n = g_lost;
  SREG = s;
  return n;
}

}  // namespace uart

ISR(USART_RX_vect) {
  uint8_t status = UCSR0A;  // read before UDR0: DOR refers to the byte in UDR0
  uint8_t b = UDR0;
  if (status & _BV(DOR0)) ++g_lost;  // at least one byte was overwritten before this one
  if (!g_rx.push(b)) ++g_lost;
}

ISR(USART_UDRE_vect) {
  uint8_t b;
  if (g_tx.pop(&b)) UDR0 = b;
  else UCSR0B &= uint8_t(~_BV(UDRIE0));
}

// UART0 driver: 500 000 baud 8N1, interrupt-driven in both directions. Written here rather than
// using Arduino's HardwareSerial because that one blocks when its buffer is full and hides
// receive overruns, and the protocol needs both: a loop that never waits and a count of lost
// bytes (DIAG uart_overruns).
#pragma once
#include <stdint.h>

#include "byte_queue.h"

namespace uart {

void begin();
rp::TxQueue& tx();              // frames queued here are sent by the UDRE interrupt
void kick();                    // start sending if bytes are queued
bool read(uint8_t* b);          // next received byte, false if none
bool rx_empty();
uint16_t lost();                // received bytes lost since boot (overrun or full ring)

}  // namespace uart

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor.
#pragma once
#include <stddef.h>
#include <stdint.h>

namespace rp {

const uint16_t kCrcInit = 0xFFFF;
uint16_t crc16(const uint8_t* data, size_t n, uint16_t crc = kCrcInit);

}  // namespace rp

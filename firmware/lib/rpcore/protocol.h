// Constants of the board protocol, version 2 (firmware/PROTOCOL.md is the specification).
#pragma once
#include <stdint.h>

namespace rp {

const uint8_t kProtocolVersion = 2;
const uint8_t kChannels = 4;
const uint8_t kHeaderSize = 8;  // type, version, seq u16, t_us u32
const uint8_t kCrcSize = 2;
const uint8_t kMinFrame = kHeaderSize + kCrcSize;
const uint8_t kMaxFrame = 254;  // decoded bytes: every frame fits one COBS block

namespace type {
enum : uint8_t {
  kSample = 0x01, kDiag = 0x02, kInfo = 0x03, kAck = 0x04, kNack = 0x05,
  kPing = 0x10, kGetInfo = 0x11, kTare = 0x12, kSetScale = 0x13, kSaveCal = 0x14,
  kLoadCal = 0x15, kStart = 0x16, kStop = 0x17, kResetDiag = 0x18, kGetDiag = 0x19,
};
}  // namespace type

namespace reason {
enum : uint8_t {
  kNone = 0x00, kUnknownType = 0x01, kBadLength = 0x02, kOutOfRange = 0x03, kBusy = 0x04,
  kBadVersion = 0x05, kBadCrc = 0x06, kBadFraming = 0x07, kEepromFail = 0x08, kCalInvalid = 0x09,
};
}  // namespace reason

// Per-channel status bits; channel i uses bits 4i..4i+3 of the sample's status word.
namespace status {
enum : uint8_t { kNotReady = 0x1, kSaturated = 0x2, kFault = 0x4, kDesync = 0x8 };
}

namespace cal_status {
enum : uint8_t { kLoaded = 0, kBlank = 1, kCorrupt = 2, kUnsaved = 3 };
}

// Payload sizes (exact) per frame type.
const uint8_t kSamplePayload = 18, kDiagPayload = 87, kInfoPayload = 45, kAckPayload = 3,
              kNackPayload = 4;

// Exact payload size of a frame type, or -1 when the type is unknown.
int16_t payload_size(uint8_t frame_type);

inline bool is_command(uint8_t frame_type) {
  return frame_type >= type::kPing && frame_type <= type::kGetDiag;
}

// Argument ranges of the commands.
const uint16_t kTareMin = 1, kTareMax = 1024;
const uint16_t kRateMinHz = 10, kRateMaxHz = 1000;
const float kScaleMinAbs = 1.0f, kScaleMaxAbs = 1e7f;

// NACK of a command whose seq and type cannot be trusted (bad CRC or framing).
const uint16_t kUntrustedSeq = 0xFFFF;
const uint8_t kUntrustedType = 0xFF;

}  // namespace rp

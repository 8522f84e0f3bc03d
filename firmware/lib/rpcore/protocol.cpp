#include "protocol.h"

namespace rp {

int16_t payload_size(uint8_t frame_type) {
  switch (frame_type) {
    case type::kSample: return kSamplePayload;
    case type::kDiag: return kDiagPayload;
    case type::kInfo: return kInfoPayload;
    case type::kAck: return kAckPayload;
    case type::kNack: return kNackPayload;
    case type::kTare: return 2;
    case type::kSetScale: return 5;
    case type::kStart: return 2;
    case type::kPing: case type::kGetInfo: case type::kSaveCal: case type::kLoadCal:
    case type::kStop: case type::kResetDiag: case type::kGetDiag: return 0;
    default: return -1;
  }
}

}  // namespace rp

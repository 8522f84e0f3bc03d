// Frame codec: header + payload + CRC, COBS, 0x00 delimiter (PROTOCOL.md "Framing").
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "protocol.h"

namespace rp {

// Largest wire size of a frame this board sends (DIAG): COBS of 8+87+2 bytes, plus delimiter.
const uint8_t kMaxBoardFrame = kHeaderSize + kDiagPayload + kCrcSize;
const uint8_t kMaxBoardWire = kMaxBoardFrame + 2;

// Frame body (header, payload, CRC) into out; returns its length (10 + payload_len).
size_t build_body(uint8_t* out, uint8_t frame_type, uint16_t seq, uint32_t t_us,
                  const uint8_t* payload, size_t payload_len);

// Whole wire frame: COBS(body) + 0x00 into wire (kMaxBoardWire bytes). Returns its length,
// 0 if the payload is longer than any board frame.
size_t build_wire(uint8_t* wire, uint8_t frame_type, uint16_t seq, uint32_t t_us,
                  const uint8_t* payload, size_t payload_len);

// Error kinds, the same names and precedence as the host decoder and the golden vectors.
namespace decode_error {
enum : uint8_t { kOk = 0, kCobs, kShort, kCrc, kVersion, kType, kLength };
}
const char* decode_error_name(uint8_t err);

struct FrameView {
  uint8_t type;
  uint8_t version;
  uint16_t seq;
  uint32_t t_us;
  const uint8_t* payload;  // points into the caller's scratch buffer
  uint8_t payload_len;
};

// Decode one packet (the bytes between two delimiters). The body is decoded into scratch
// (cap bytes; a packet that does not fit is a `cobs` error, like an overlong run on the host).
// On success fills `out` and returns kOk; otherwise the error kind. `out` header fields are
// filled as soon as the CRC passed (so a NACK can echo a trustworthy seq and type).
uint8_t decode_packet(const uint8_t* packet, size_t n, uint8_t* scratch, size_t cap, FrameView* out);

// Payloads of the frames the board sends.
struct SampleFields {
  int32_t counts[kChannels];
  uint16_t status;
  int32_t total_mn;
};
struct DiagFields {
  uint16_t rate_dhz[kChannels];
  uint32_t good[kChannels];
  uint32_t saturated[kChannels];
  uint32_t fault[kChannels];
  uint32_t frames_sent;
  uint16_t uart_overruns;
  uint16_t rx_errors;
  uint16_t worst_loop_us;
  uint32_t uptime_s;
  uint8_t reset_cause;
  uint32_t desync[kChannels];
};
struct InfoFields {
  uint8_t fw_version[3];
  uint8_t protocol;
  uint32_t board_id;
  uint8_t channels;
  uint16_t rate_hz;
  uint8_t streaming;
  uint8_t cal_status;
  int32_t offsets[kChannels];
  float scales[kChannels];
};

// Each returns the payload length (exactly the protocol's size for the type).
uint8_t pack_sample(uint8_t* out, const SampleFields& f);
uint8_t pack_diag(uint8_t* out, const DiagFields& f);
uint8_t pack_info(uint8_t* out, const InfoFields& f);
uint8_t pack_ack(uint8_t* out, uint16_t cmd_seq, uint8_t cmd_type);
uint8_t pack_nack(uint8_t* out, uint16_t cmd_seq, uint8_t cmd_type, uint8_t why);

}  // namespace rp

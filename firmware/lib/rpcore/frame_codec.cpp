#include "frame_codec.h"

#include "bytes.h"
#include "cobs.h"
#include "crc16.h"

namespace rp {

size_t build_body(uint8_t* out, uint8_t frame_type, uint16_t seq, uint32_t t_us,
                  const uint8_t* payload, size_t payload_len) {
  out[0] = frame_type;
  out[1] = kProtocolVersion;
  put_u16(out + 2, seq);
  put_u32(out + 4, t_us);
  memcpy(out + kHeaderSize, payload, payload_len);
  size_t n = kHeaderSize + payload_len;
  put_u16(out + n, crc16(out, n));
  return n + kCrcSize;
}

size_t build_wire(uint8_t* wire, uint8_t frame_type, uint16_t seq, uint32_t t_us,
                  const uint8_t* payload, size_t payload_len) {
  if (payload_len > kDiagPayload) return 0;  // the board never sends more; keeps the stack small
  uint8_t body[kMaxBoardFrame];
  size_t n = build_body(body, frame_type, seq, t_us, payload, payload_len);
  size_t w = cobs_encode(body, n, wire);
  wire[w] = 0x00;
  return w + 1;
}

const char* decode_error_name(uint8_t err) {
  switch (err) {
    case decode_error::kOk: return "ok";
    case decode_error::kCobs: return "cobs";
    case decode_error::kShort: return "short";
    case decode_error::kCrc: return "crc";
    case decode_error::kVersion: return "version";
    case decode_error::kType: return "type";
    case decode_error::kLength: return "length";
    default: return "?";
  }
}

uint8_t decode_packet(const uint8_t* packet, size_t n, uint8_t* scratch, size_t cap, FrameView* out) {
  int len = cobs_decode(packet, n, scratch, cap);
  if (len < 0) return decode_error::kCobs;
  if (len < kMinFrame) return decode_error::kShort;
  size_t body = size_t(len) - kCrcSize;
  if (crc16(scratch, body) != get_u16(scratch + body)) return decode_error::kCrc;
  out->type = scratch[0];
  out->version = scratch[1];
  out->seq = get_u16(scratch + 2);
  out->t_us = get_u32(scratch + 4);
  out->payload = scratch + kHeaderSize;
  out->payload_len = uint8_t(body - kHeaderSize);
  if (out->version != kProtocolVersion) return decode_error::kVersion;
  int16_t expected = payload_size(out->type);
  if (expected < 0) return decode_error::kType;
  if (expected != out->payload_len) return decode_error::kLength;
  return decode_error::kOk;
}

uint8_t pack_sample(uint8_t* out, const SampleFields& f) {
  Writer w(out);
  for (uint8_t i = 0; i < kChannels; ++i) w.i24(f.counts[i]);
  w.u16(f.status);
  w.u32(uint32_t(f.total_mn));
  return w.n;
}

uint8_t pack_diag(uint8_t* out, const DiagFields& f) {
  Writer w(out);
  for (uint8_t i = 0; i < kChannels; ++i) w.u16(f.rate_dhz[i]);
  for (uint8_t i = 0; i < kChannels; ++i) w.u32(f.good[i]);
  for (uint8_t i = 0; i < kChannels; ++i) w.u32(f.saturated[i]);
  for (uint8_t i = 0; i < kChannels; ++i) w.u32(f.fault[i]);
  w.u32(f.frames_sent);
  w.u16(f.uart_overruns);
  w.u16(f.rx_errors);
  w.u16(f.worst_loop_us);
  w.u32(f.uptime_s);
  w.u8(f.reset_cause);
  for (uint8_t i = 0; i < kChannels; ++i) w.u32(f.desync[i]);
  return w.n;
}

uint8_t pack_info(uint8_t* out, const InfoFields& f) {
  Writer w(out);
  for (uint8_t i = 0; i < 3; ++i) w.u8(f.fw_version[i]);
  w.u8(f.protocol);
  w.u32(f.board_id);
  w.u8(f.channels);
  w.u16(f.rate_hz);
  w.u8(f.streaming);
  w.u8(f.cal_status);
  for (uint8_t i = 0; i < kChannels; ++i) w.u32(uint32_t(f.offsets[i]));
  for (uint8_t i = 0; i < kChannels; ++i) w.f32(f.scales[i]);
  return w.n;
}

uint8_t pack_ack(uint8_t* out, uint16_t cmd_seq, uint8_t cmd_type) {
  Writer w(out);
  w.u16(cmd_seq);
  w.u8(cmd_type);
  return w.n;
}

uint8_t pack_nack(uint8_t* out, uint16_t cmd_seq, uint8_t cmd_type, uint8_t why) {
  Writer w(out);
  w.u16(cmd_seq);
  w.u8(cmd_type);
  w.u8(why);
  return w.n;
}

}  // namespace rp

// The board's behaviour (PROTOCOL.md "Behaviour"): streaming, DIAG, tare, calibration and the
// commands. Hardware-free: the sketch feeds it time, bursts and received bytes, and drains the
// TX queue into the UART; the host tests drive the same object.
#pragma once
#include <stdint.h>

#include "byte_queue.h"
#include "calibration.h"
#include "commands.h"
#include "frame_codec.h"
#include "protocol.h"
#include "sampler.h"

namespace rp {

struct BoardConfig {
  uint8_t fw_version[3];
  uint16_t native_rate_hz;  // the chips' conversion rate (HX711 RATE pin: 80 or 10)
  uint32_t diag_period_us;  // 1 s
  uint16_t cal_eeprom_addr; // where the calibration record lives
};

class Board {
 public:
  Board(TxQueue& tx, Eeprom& eeprom, const BoardConfig& cfg);

  // Boot: one 0x00, the calibration from EEPROM (defaults if blank or corrupt), streaming.
  void begin(uint32_t now_us, uint8_t reset_cause, uint32_t board_id);

  // Sampling: ask with the chips' ready mask; read the bus when due, then hand over the burst.
  bool sample_due(uint32_t now_us, uint8_t ready) { return sampler_.due(now_us, ready); }
  void on_burst(uint32_t t_us, uint8_t ready, const int32_t raw[kChannels], uint8_t desync = 0);

  // Received bytes. Feed only while rx_ready(): the TX queue then has room for any reply, so
  // no answer is ever dropped (unread bytes wait in the UART's receive ring instead).
  bool rx_ready() const { return tx_.space() >= kReplyReserve; }
  void on_rx_byte(uint8_t b, uint32_t now_us);

  // Timers and background work: DIAG each second, the EEPROM save.
  // uart_lost_total: bytes the UART driver lost since boot (overrun or full ring).
  void poll(uint32_t now_us, uint16_t uart_lost_total);

  // Work time of one main-loop iteration (for DIAG worst_loop_us).
  void note_loop_us(uint32_t us) {
    if (us > worst_loop_us_) worst_loop_us_ = us > 0xFFFF ? 0xFFFF : uint16_t(us);
  }

  const Calibration& calibration() const { return cal_; }
  uint8_t cal_status() const { return cal_status_; }
  bool streaming() const { return streaming_; }
  uint16_t rate_hz() const { return rate_hz_; }
  bool tare_running() const { return tare_left_ != 0; }
  uint8_t fault_mask() const { return sampler_.fault_mask(); }

 private:
  // TX queue space rules, so that no reply is ever dropped: frames the board sends by itself
  // (SAMPLE, the periodic DIAG) leave room for the two replies that can come due later (TARE,
  // SAVE_CAL); a command is read only when its reply (DIAG or INFO, then the ACK) fits too.
  static const uint8_t kNackWire = kHeaderSize + kNackPayload + kCrcSize + 2;
  static const uint8_t kDeferredReserve = 2 * kNackWire;
  static const uint8_t kReplyReserve = kMaxBoardWire + kNackWire + kDeferredReserve;

  void reset_state(uint32_t now_us);
  bool send(uint8_t frame_type, uint32_t t_us, const uint8_t* payload, uint8_t n, uint8_t reserve);
  void reply(uint16_t seq, uint8_t cmd_type, uint8_t why, uint32_t now_us);
  void handle(const Command& c, uint32_t now_us);
  void diag_fields(DiagFields* f) const;
  void info_fields(InfoFields* f) const;
  void send_diag(uint32_t now_us, uint8_t reserve);
  void send_info(uint32_t now_us);
  void finish_tare(uint32_t now_us);
  void calibration_changed();  // after TARE or SET_SCALE
  void use_calibration();      // after any change of cal_

  TxQueue& tx_;
  CalStore store_;
  BoardConfig cfg_;
  Sampler sampler_;

  uint16_t seq_;
  uint32_t board_id_;
  uint8_t reset_cause_;
  Calibration cal_;
  float mn_per_count_[kChannels];
  uint8_t cal_status_;
  bool cal_changed_during_save_;

  bool streaming_;
  uint16_t rate_hz_;
  uint32_t frame_period_us_;  // 0: every sample
  uint32_t next_frame_us_;

  uint32_t next_diag_us_;
  bool after_burst_;  // this loop pass read the bus: the chips are a period from their next data
  uint32_t uptime_s_;
  uint32_t frames_sent_;
  uint16_t rx_errors_;
  uint16_t uart_lost_total_;
  uint16_t uart_lost_base_;
  uint16_t worst_loop_us_;

  uint16_t tare_left_;
  uint16_t tare_seq_;
  int64_t tare_sum_[kChannels];  // 1024 x 24-bit counts overflow 32 bits
  uint16_t tare_n_[kChannels];

  uint16_t save_seq_;
  uint16_t rate_dhz_[kChannels];  // measured at each periodic DIAG

  uint8_t rx_buf_[kMaxCommandPacket];
  uint8_t rx_len_;
  bool rx_overlong_;  // more bytes than any command: refused at the next delimiter
};

}  // namespace rp

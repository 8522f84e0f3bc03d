#include "board.h"

#include <string.h>

namespace rp {

namespace {

uint16_t inc_sat16(uint16_t v) { return v == 0xFFFF ? v : uint16_t(v + 1); }

// Mean of a tare, rounded half away from zero.
int32_t rounded_mean(int64_t sum, uint16_t n) {
  int64_t half = n / 2;
  return int32_t((sum >= 0 ? sum + half : sum - half) / n);
}

}  // namespace

Board::Board(TxQueue& tx, Eeprom& eeprom, const BoardConfig& cfg)
    : tx_(tx), store_(eeprom, cfg.cal_eeprom_addr), cfg_(cfg),
      sampler_(1000000UL / cfg.native_rate_hz) {
  board_id_ = 0;
  reset_cause_ = 0;
  calibration_defaults(&cal_);
  cal_status_ = cal_status::kBlank;
  use_calibration();
  reset_state(0);
}

void Board::begin(uint32_t now_us, uint8_t reset_cause, uint32_t board_id) {
  board_id_ = board_id;
  reset_cause_ = reset_cause;
  calibration_defaults(&cal_);
  cal_status_ = store_.load(&cal_);
  use_calibration();
  reset_state(now_us);
  tx_.push(uint8_t(0x00));  // lets a receiver that joined mid-frame resynchronise
}

void Board::reset_state(uint32_t now_us) {
  seq_ = 0;
  sampler_.begin(now_us);
  cal_changed_during_save_ = false;
  streaming_ = true;
  rate_hz_ = cfg_.native_rate_hz;
  frame_period_us_ = 0;
  next_frame_us_ = now_us;
  next_diag_us_ = now_us + cfg_.diag_period_us;
  after_burst_ = false;
  uptime_s_ = 0;
  frames_sent_ = 0;
  rx_errors_ = 0;
  uart_lost_total_ = uart_lost_base_ = 0;
  worst_loop_us_ = 0;
  tare_left_ = 0;
  memset(rate_dhz_, 0, sizeof rate_dhz_);
  rx_len_ = 0;
  rx_overlong_ = false;
}

bool Board::send(uint8_t frame_type, uint32_t t_us, const uint8_t* payload, uint8_t n, uint8_t reserve) {
  uint8_t wire[kMaxBoardWire];
  // Every frame gets a number, sent or not, so that a frame lost to a full queue is a gap.
  size_t w = build_wire(wire, frame_type, seq_++, t_us, payload, n);
  if (w + reserve > tx_.space() || !tx_.push(wire, uint16_t(w))) return false;
  ++frames_sent_;
  return true;
}

void Board::reply(uint16_t seq, uint8_t cmd_type, uint8_t why, uint32_t now_us) {
  // Always fits: see the reserves in board.h.
  uint8_t p[kNackPayload];
  if (why == reason::kNone) send(type::kAck, now_us, p, pack_ack(p, seq, cmd_type), 0);
  else send(type::kNack, now_us, p, pack_nack(p, seq, cmd_type, why), 0);
}

void Board::on_burst(uint32_t t_us, uint8_t ready, const int32_t raw[kChannels], uint8_t desync) {
  Sample s;
  sampler_.take(t_us, ready, raw, &s, desync);
  SampleFields f;
  for (uint8_t k = 0; k < kChannels; ++k) f.counts[k] = s.counts[k];
  f.status = s.status_word();
  f.total_mn = calibrated_total_mn(s.counts, s.status, cal_, mn_per_count_);
  after_burst_ = true;

  if (tare_left_) {
    for (uint8_t k = 0; k < kChannels; ++k) {
      if (s.fresh & (1u << k)) {
        tare_sum_[k] += s.counts[k];
        ++tare_n_[k];
      }
    }
    if (--tare_left_ == 0) finish_tare(t_us);
  }

  if (!streaming_) return;
  if (frame_period_us_) {
    // Decimation: send the latest sample once per frame period.
    if (int32_t(t_us - next_frame_us_) < 0) return;
    next_frame_us_ += frame_period_us_;
    if (int32_t(t_us - next_frame_us_) >= 0) next_frame_us_ = t_us + frame_period_us_;
  }
  uint8_t p[kSamplePayload];
  send(type::kSample, t_us, p, pack_sample(p, f), kDeferredReserve);
}

void Board::finish_tare(uint32_t now_us) {
  // A channel that gave no sample during the tare (FAULT) keeps its offset.
  for (uint8_t k = 0; k < kChannels; ++k) {
    if (tare_n_[k]) cal_.offsets[k] = rounded_mean(tare_sum_[k], tare_n_[k]);
  }
  calibration_changed();
  reply(tare_seq_, type::kTare, reason::kNone, now_us);
}

void Board::use_calibration() { mn_per_count(cal_, mn_per_count_); }

void Board::calibration_changed() {
  use_calibration();
  cal_status_ = cal_status::kUnsaved;
  if (store_.busy()) cal_changed_during_save_ = true;  // the record being written is stale
}

void Board::on_rx_byte(uint8_t b, uint32_t now_us) {
  if (b != 0x00) {
    if (rx_len_ < sizeof rx_buf_) rx_buf_[rx_len_++] = b;
    else rx_overlong_ = true;
    return;
  }
  uint8_t n = rx_len_;
  bool overlong = rx_overlong_;
  rx_len_ = 0;
  rx_overlong_ = false;
  if (n == 0 && !overlong) return;  // idle delimiter
  // An overlong packet is refused on its length alone (parse_command does not read it).
  Command c = parse_command(rx_buf_, overlong ? kMaxCommandPacket + 1 : n);
  handle(c, now_us);
}

void Board::handle(const Command& c, uint32_t now_us) {
  if (c.reason != reason::kNone) {
    if (c.reason == reason::kBadCrc || c.reason == reason::kBadFraming) rx_errors_ = inc_sat16(rx_errors_);
    reply(c.seq, c.type, c.reason, now_us);
    return;
  }
  uint8_t why = reason::kNone;
  switch (c.type) {
    case type::kPing:
      break;
    case type::kGetInfo:
      send_info(now_us);
      break;
    case type::kTare:
      if (tare_left_) {
        why = reason::kBusy;
        break;
      }
      memset(tare_sum_, 0, sizeof tare_sum_);
      memset(tare_n_, 0, sizeof tare_n_);
      tare_left_ = c.n_samples;
      tare_seq_ = c.seq;
      return;  // ACK when the last sample is in
    case type::kSetScale:
      cal_.scales[c.channel] = c.counts_per_n;
      calibration_changed();
      break;
    case type::kSaveCal:
      if (!store_.begin_save(cal_)) {
        why = reason::kBusy;
        break;
      }
      cal_changed_during_save_ = false;
      save_seq_ = c.seq;
      return;  // ACK or NACK once written and verified
    case type::kLoadCal: {
      if (store_.busy()) {
        why = reason::kBusy;
        break;
      }
      Calibration loaded;
      if (store_.load(&loaded) != cal_status::kLoaded) {
        why = reason::kCalInvalid;
        break;
      }
      cal_ = loaded;
      use_calibration();
      cal_status_ = cal_status::kLoaded;
      break;
    }
    case type::kStart: {
      uint16_t rate = c.rate_hz ? c.rate_hz : cfg_.native_rate_hz;
      if (rate > cfg_.native_rate_hz) {  // the chips cannot deliver it
        why = reason::kOutOfRange;
        break;
      }
      rate_hz_ = rate;
      frame_period_us_ = rate == cfg_.native_rate_hz ? 0 : 1000000UL / rate;
      next_frame_us_ = now_us;
      streaming_ = true;
      break;
    }
    case type::kStop:
      streaming_ = false;
      break;
    case type::kResetDiag:
      sampler_.reset_counters();
      frames_sent_ = 0;
      rx_errors_ = 0;
      uart_lost_base_ = uart_lost_total_;
      worst_loop_us_ = 0;
      break;
    case type::kGetDiag:
      send_diag(now_us, 0);
      break;
    default:
      why = reason::kUnknownType;  // unreachable: parse_command admits only commands
      break;
  }
  reply(c.seq, c.type, why, now_us);
}

void Board::poll(uint32_t now_us, uint16_t uart_lost_total) {
  uart_lost_total_ = uart_lost_total;
  CalStore::SaveState s = store_.poll();
  if (s == CalStore::kDone) {
    cal_status_ = cal_changed_during_save_ ? cal_status::kUnsaved : cal_status::kLoaded;
    reply(save_seq_, type::kSaveCal, reason::kNone, now_us);
  } else if (s == CalStore::kFailed) {
    cal_status_ = cal_status::kUnsaved;
    reply(save_seq_, type::kSaveCal, reason::kEepromFail, now_us);
  }
  // The periodic DIAG (a few hundred us of work) goes out right after a burst, so that it never
  // delays the next one: at most one conversion period late (half a second if no burst comes).
  int32_t late = int32_t(now_us - next_diag_us_);
  bool quiet_time = after_burst_ || late > int32_t(cfg_.diag_period_us / 2);
  after_burst_ = false;
  if (late >= 0 && quiet_time) {
    while (int32_t(now_us - next_diag_us_) >= 0) {  // more than once only after a long stall
      next_diag_us_ += cfg_.diag_period_us;
      ++uptime_s_;
    }
    sampler_.rates_dhz(rate_dhz_);
    send_diag(now_us, kDeferredReserve);
  }
}

void Board::diag_fields(DiagFields* f) const {
  for (uint8_t k = 0; k < kChannels; ++k) f->rate_dhz[k] = rate_dhz_[k];
  for (uint8_t k = 0; k < kChannels; ++k) {
    const ChipCounters& c = sampler_.counters(k);
    f->good[k] = c.good;
    f->saturated[k] = c.saturated;
    f->fault[k] = c.faults;
    f->desync[k] = c.desyncs;
  }
  f->frames_sent = frames_sent_;
  uint16_t lost = uint16_t(uart_lost_total_ - uart_lost_base_);
  f->uart_overruns = lost;
  f->rx_errors = rx_errors_;
  f->worst_loop_us = worst_loop_us_;
  f->uptime_s = uptime_s_;
  f->reset_cause = reset_cause_;
}

void Board::send_diag(uint32_t now_us, uint8_t reserve) {
  DiagFields f;
  diag_fields(&f);
  uint8_t p[kDiagPayload];
  send(type::kDiag, now_us, p, pack_diag(p, f), reserve);
  worst_loop_us_ = 0;
}

void Board::info_fields(InfoFields* f) const {
  for (uint8_t i = 0; i < 3; ++i) f->fw_version[i] = cfg_.fw_version[i];
  f->protocol = kProtocolVersion;
  f->board_id = board_id_;
  f->channels = kChannels;
  f->rate_hz = rate_hz_;
  f->streaming = streaming_ ? 1 : 0;
  f->cal_status = cal_status_;
  for (uint8_t k = 0; k < kChannels; ++k) {
    f->offsets[k] = cal_.offsets[k];
    f->scales[k] = cal_.scales[k];
  }
}

void Board::send_info(uint32_t now_us) {
  InfoFields f;
  info_fields(&f);
  uint8_t p[kInfoPayload];
  send(type::kInfo, now_us, p, pack_info(p, f), 0);
}

}  // namespace rp

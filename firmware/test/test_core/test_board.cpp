// The board's behaviour, driven through its public interface with model time, bursts and bytes.
#include <math.h>
#include <string.h>

#include <vector>

#include "board.h"
#include "bytes.h"
#include "check.h"
#include "fake_eeprom.h"
#include "frame_codec.h"
#include "test_util.h"

namespace {

struct Frame {
  uint8_t type;
  uint16_t seq;
  uint32_t t_us;
  std::vector<uint8_t> p;
  Frame() : type(0), seq(0), t_us(0) {}
  uint16_t u16(size_t at) const { return rp::get_u16(&p[at]); }
  uint32_t u32(size_t at) const { return rp::get_u32(&p[at]); }
  int32_t count(int k) const {
    uint32_t raw = uint32_t(p[3 * k]) | (uint32_t(p[3 * k + 1]) << 8) | (uint32_t(p[3 * k + 2]) << 16);
    return (raw & 0x800000u) ? int32_t(raw | 0xFF000000u) : int32_t(raw);
  }
  int32_t total_mn() const { return int32_t(u32(14)); }
};

const rp::BoardConfig kConfig = {{1, 0, 0}, 80, 1000000UL, 16};

struct Rig {
  FakeEeprom ee;
  rp::TxQueue tx;
  rp::Board board;
  uint32_t now;
  uint32_t next_conv;
  int32_t counts[4];
  uint8_t ready_mask;  // chips that answer
  uint8_t desync_mask; // chips out of step in every burst
  std::vector<uint8_t> rx;
  std::vector<Frame> frames;
  int bad_frames;
  int leading_zeros;
  bool drain;

  Rig() : board(tx, ee, kConfig), now(0), next_conv(5000), ready_mask(0x0F), desync_mask(0), bad_frames(0),
          leading_zeros(0), drain(true) {
    for (int k = 0; k < 4; ++k) counts[k] = 1000 * (k + 1);
  }
  void boot(uint8_t reset_cause = 1) {
    board.begin(now, reset_cause, 0xC0FFEE01u);
    collect();
  }
  void collect() {
    uint8_t b;
    while (drain && tx.pop(&b)) {
      if (b != 0) {
        rx.push_back(b);
        continue;
      }
      if (rx.empty()) {
        ++leading_zeros;
        continue;
      }
      uint8_t scratch[300];
      rp::FrameView f;
      if (rp::decode_packet(rx.data(), rx.size(), scratch, sizeof scratch, &f) == rp::decode_error::kOk) {
        Frame fr;
        fr.type = f.type;
        fr.seq = f.seq;
        fr.t_us = f.t_us;
        fr.p.assign(f.payload, f.payload + f.payload_len);
        frames.push_back(fr);
      } else {
        ++bad_frames;
      }
      rx.clear();
    }
  }
  // Advance model time in 500 us steps: the chips convert every 12.5 ms.
  void run_us(uint32_t us, uint16_t lost = 0) {
    uint32_t end = now + us;
    while (int32_t(end - now) > 0) {
      now += 500;
      uint8_t ready = int32_t(now - next_conv) >= 0 ? ready_mask : 0;
      if (board.sample_due(now, ready)) {
        board.on_burst(now, ready, counts, uint8_t(desync_mask & ready));
        if (ready) next_conv += 12500;
      }
      if (int32_t(now - next_conv) >= 12500) next_conv += 12500;  // a dead chip does not hold time
      board.poll(now, lost);
      collect();
    }
  }
  void send(uint8_t type, uint16_t seq, const uint8_t* payload = 0, size_t n = 0) {
    uint8_t pkt[64];
    size_t len = tu::command_packet(pkt, type, seq, payload, n);
    feed(pkt, len);
    feed_byte(0);
  }
  void feed(const uint8_t* p, size_t n) {
    for (size_t i = 0; i < n; ++i) feed_byte(p[i]);
  }
  void feed_byte(uint8_t b) {
    while (!board.rx_ready()) run_us(500);
    board.on_rx_byte(b, now);
    collect();
  }
  std::vector<Frame> of_type(uint8_t t) const {
    std::vector<Frame> out;
    for (size_t i = 0; i < frames.size(); ++i)
      if (frames[i].type == t) out.push_back(frames[i]);
    return out;
  }
  // The ACK/NACK to command `seq`; type 0 if none arrived.
  Frame reply_to(uint16_t seq) const {
    for (size_t i = 0; i < frames.size(); ++i) {
      const Frame& f = frames[i];
      if ((f.type == rp::type::kAck || f.type == rp::type::kNack) && f.u16(0) == seq) return f;
    }
    return Frame();
  }
  int replies_to(uint16_t seq) const {
    int n = 0;
    for (size_t i = 0; i < frames.size(); ++i) {
      const Frame& f = frames[i];
      n += (f.type == rp::type::kAck || f.type == rp::type::kNack) && f.u16(0) == seq;
    }
    return n;
  }
  bool no_seq_gap() const {
    for (size_t i = 1; i < frames.size(); ++i)
      if (uint16_t(frames[i - 1].seq + 1) != frames[i].seq) return false;
    return !frames.empty() && frames[0].seq == 0;
  }
};

void u16_payload(uint8_t* p, uint16_t v) { rp::put_u16(p, v); }

}  // namespace

TEST(boot_sends_zero_then_streams_numbered_samples) {
  Rig r;
  r.boot();
  CHECK_EQ(r.leading_zeros, 1);
  r.run_us(1000000 - 1000);
  std::vector<Frame> s = r.of_type(rp::type::kSample);
  CHECK(s.size() >= 79 && s.size() <= 80);
  CHECK(r.no_seq_gap());
  CHECK_EQ(s[0].count(2), 3000);
  CHECK_EQ(s[0].u16(12), 0);  // status: all fresh
  // Boot defaults: offsets 0, scales 1 count/N.
  CHECK_EQ(s[0].total_mn(), 1000 * (1000 + 2000 + 3000 + 4000));
  uint32_t dt = s[5].t_us - s[4].t_us;
  CHECK(dt >= 12000 && dt <= 13000);
  CHECK_EQ(r.bad_frames, 0);
}

TEST(ping_and_info) {
  Rig r;
  r.boot();
  r.run_us(20000);
  r.send(rp::type::kPing, 7);
  Frame a = r.reply_to(7);
  CHECK_EQ(a.type, rp::type::kAck);
  CHECK_EQ(a.p[2], rp::type::kPing);
  r.send(rp::type::kGetInfo, 8);
  std::vector<Frame> info = r.of_type(rp::type::kInfo);
  CHECK_EQ(info.size(), 1);
  CHECK(info[0].seq < r.reply_to(8).seq);  // INFO first, then the ACK
  const Frame& i = info[0];
  CHECK_EQ(i.p[0], 1);
  CHECK_EQ(i.p[3], rp::kProtocolVersion);
  CHECK_EQ(i.u32(4), 0xC0FFEE01u);
  CHECK_EQ(i.p[8], 4);
  CHECK_EQ(i.u16(9), 80);
  CHECK_EQ(i.p[11], 1);
  CHECK_EQ(i.p[12], rp::cal_status::kBlank);
  CHECK(rp::get_f32(&i.p[29]) == 1.0f);
}

TEST(tare_averages_the_next_n_samples) {
  Rig r;
  r.boot();
  r.run_us(50000);
  uint8_t p[2];
  u16_payload(p, 4);
  r.counts[0] = 8300;
  r.send(rp::type::kTare, 9, p, 2);
  CHECK(r.board.tare_running());
  u16_payload(p, 8);
  r.send(rp::type::kTare, 10, p, 2);  // while one runs
  CHECK_EQ(r.reply_to(10).type, rp::type::kNack);
  CHECK_EQ(r.reply_to(10).p[3], rp::reason::kBusy);
  CHECK_EQ(r.reply_to(9).type, 0);  // not yet: ACK when done
  r.run_us(12500);
  r.counts[0] = 8304;
  r.run_us(3 * 12500 + 1000);
  Frame a = r.reply_to(9);
  CHECK_EQ(a.type, rp::type::kAck);
  CHECK_EQ(a.p[2], rp::type::kTare);
  CHECK(!r.board.tare_running());
  // 4 samples: 8300 then 8304 x 3 -> 8303.
  CHECK_EQ(r.board.calibration().offsets[0], 8303);
  CHECK_EQ(r.board.calibration().offsets[1], 2000);
  CHECK_EQ(r.board.cal_status(), rp::cal_status::kUnsaved);
  r.run_us(20000);
  std::vector<Frame> s = r.of_type(rp::type::kSample);
  CHECK_EQ(s.back().total_mn(), 1000);  // 8304 - 8303, at 1 count/N
  CHECK_EQ(r.replies_to(9), 1);
}

TEST(scale_save_and_reload_after_reset) {
  Rig r;
  r.boot();
  uint8_t p[5];
  p[0] = 1;
  rp::put_f32(p + 1, 2240.0f);
  r.send(rp::type::kSetScale, 11, p, 5);
  CHECK_EQ(r.reply_to(11).type, rp::type::kAck);
  CHECK(r.board.calibration().scales[1] == 2240.0f);
  CHECK_EQ(r.board.cal_status(), rp::cal_status::kUnsaved);
  r.send(rp::type::kLoadCal, 12);  // nothing saved yet
  CHECK_EQ(r.reply_to(12).type, rp::type::kNack);
  CHECK_EQ(r.reply_to(12).p[3], rp::reason::kCalInvalid);
  CHECK(r.board.calibration().scales[1] == 2240.0f);  // current values kept
  r.send(rp::type::kSaveCal, 13);
  r.send(rp::type::kSaveCal, 14);  // a second save while the first is writing
  CHECK_EQ(r.reply_to(14).p[3], rp::reason::kBusy);
  r.run_us(100000);
  CHECK_EQ(r.reply_to(13).type, rp::type::kAck);
  CHECK_EQ(r.board.cal_status(), rp::cal_status::kLoaded);
  CHECK(!r.ee.write_while_busy);

  // A reset: a new board object on the same EEPROM.
  rp::TxQueue tx2;
  rp::Board b2(tx2, r.ee, kConfig);
  b2.begin(0, 2, 1);
  CHECK_EQ(b2.cal_status(), rp::cal_status::kLoaded);
  CHECK(b2.calibration().scales[1] == 2240.0f);
  CHECK(b2.calibration().scales[0] == 1.0f);

  // LOAD_CAL brings back the saved values after an unsaved change.
  p[0] = 1;
  rp::put_f32(p + 1, 5000.0f);
  r.send(rp::type::kSetScale, 15, p, 5);
  r.send(rp::type::kLoadCal, 16);
  CHECK_EQ(r.reply_to(16).type, rp::type::kAck);
  CHECK(r.board.calibration().scales[1] == 2240.0f);
  CHECK_EQ(r.board.cal_status(), rp::cal_status::kLoaded);
}

TEST(corrupt_eeprom_boots_with_defaults_flagged) {
  Rig r;
  r.boot();
  uint8_t p[5];
  p[0] = 0;
  rp::put_f32(p + 1, 3000.0f);
  r.send(rp::type::kSetScale, 1, p, 5);
  r.send(rp::type::kSaveCal, 2);
  r.run_us(100000);
  r.ee.mem[16 + 20] ^= 0x10;
  rp::TxQueue tx2;
  rp::Board b2(tx2, r.ee, kConfig);
  b2.begin(0, 1, 1);
  CHECK_EQ(b2.cal_status(), rp::cal_status::kCorrupt);
  CHECK(b2.calibration().scales[0] == 1.0f);
}

TEST(eeprom_failure_is_nacked) {
  Rig r;
  r.ee.stuck_addr = 16 + 3;
  r.boot();
  uint8_t p[2];
  u16_payload(p, 1);
  r.send(rp::type::kTare, 1, p, 2);  // changes offset 0, whose bytes include the stuck cell
  r.run_us(30000);
  r.send(rp::type::kSaveCal, 2);
  r.run_us(100000);
  CHECK_EQ(r.reply_to(2).type, rp::type::kNack);
  CHECK_EQ(r.reply_to(2).p[3], rp::reason::kEepromFail);
  CHECK_EQ(r.board.cal_status(), rp::cal_status::kUnsaved);
}

TEST(start_stop_and_decimation) {
  Rig r;
  r.boot();
  uint8_t p[2];
  u16_payload(p, 200);
  r.send(rp::type::kStart, 1, p, 2);
  CHECK_EQ(r.reply_to(1).type, rp::type::kNack);
  CHECK_EQ(r.reply_to(1).p[3], rp::reason::kOutOfRange);  // HX711s give 80 Hz at most
  r.send(rp::type::kStop, 2);
  CHECK_EQ(r.reply_to(2).type, rp::type::kAck);
  size_t before = r.of_type(rp::type::kSample).size();
  r.run_us(2050000);
  CHECK_EQ(r.of_type(rp::type::kSample).size(), before);
  CHECK_EQ(r.of_type(rp::type::kDiag).size(), 2);  // DIAG continues
  u16_payload(p, 40);
  r.send(rp::type::kStart, 3, p, 2);
  CHECK_EQ(r.board.rate_hz(), 40);
  before = r.of_type(rp::type::kSample).size();
  r.run_us(2000000);
  size_t n = r.of_type(rp::type::kSample).size() - before;
  CHECK(n >= 78 && n <= 82);
  u16_payload(p, 0);
  r.send(rp::type::kStart, 4, p, 2);
  CHECK_EQ(r.board.rate_hz(), 80);
  before = r.of_type(rp::type::kSample).size();
  r.run_us(1000000);
  n = r.of_type(rp::type::kSample).size() - before;
  CHECK(n >= 79 && n <= 81);
  CHECK(r.no_seq_gap());
}

TEST(diag_every_second_and_reset) {
  Rig r;
  r.boot(8);
  r.run_us(3000000 + 14000, 5);
  std::vector<Frame> d = r.of_type(rp::type::kDiag);
  CHECK_EQ(d.size(), 3);
  const Frame& last = d.back();
  // Each DIAG goes out with the first burst after its second is up (the burst never waits).
  for (size_t i = 0; i < d.size(); ++i) CHECK(d[i].t_us >= (i + 1) * 1000000u && d[i].t_us < (i + 1) * 1000000u + 13000);
  uint32_t dt = d[2].t_us - d[1].t_us;
  CHECK(dt >= 987000 && dt <= 1013000);
  CHECK_EQ(last.u16(0), 800);        // rate_dhz chip 1
  CHECK(last.u32(8) >= 238);         // good
  CHECK_EQ(last.u32(24), 0);         // saturated
  CHECK_EQ(last.u32(40), 0);         // fault
  CHECK(last.u32(56) >= 240);        // frames_sent
  CHECK_EQ(last.u16(60), 5);         // uart_overruns
  CHECK_EQ(last.u32(66), 3);         // uptime_s
  CHECK_EQ(last.p[70], 8);           // reset_cause
  CHECK_EQ(last.p.size(), rp::kDiagPayload);
  CHECK_EQ(last.u32(71), 0);         // desync: none
  r.send(rp::type::kResetDiag, 5);
  r.send(rp::type::kGetDiag, 6);
  std::vector<Frame> d2 = r.of_type(rp::type::kDiag);
  const Frame& now = d2.back();
  CHECK(now.seq < r.reply_to(6).seq);
  CHECK(now.u32(8) <= 1);
  CHECK_EQ(now.u16(60), 0);          // counted from the reset on
  CHECK_EQ(now.u32(66), 3);          // uptime is not a counter
  CHECK(now.u32(56) <= 3);
}

TEST(diag_still_comes_when_no_chip_answers) {
  Rig r;
  r.ready_mask = 0;  // every chip dead: heartbeat samples only
  r.boot();
  r.run_us(3100000);
  std::vector<Frame> d = r.of_type(rp::type::kDiag);
  CHECK_EQ(d.size(), 3);
  CHECK_EQ(d.back().u32(40), 1);  // one fault event per chip
  std::vector<Frame> s = r.of_type(rp::type::kSample);
  CHECK(s.size() >= 230);         // one frame per period
  CHECK_EQ(s.back().u16(12), 0x5555);
}

TEST(dead_chip_faults_and_the_stream_goes_on) {
  Rig r;
  r.boot();
  r.run_us(200000);
  r.ready_mask = 0x0D;  // chip 2 (index 1) stops answering
  r.run_us(1000000);
  std::vector<Frame> s = r.of_type(rp::type::kSample);
  const Frame& last = s.back();
  CHECK_EQ((last.u16(12) >> 4) & 0xF, rp::status::kNotReady | rp::status::kFault);
  CHECK_EQ(last.u16(12) & 0xF, 0);
  // The total leaves the dead channel out.
  CHECK_EQ(last.total_mn(), 1000 * (1000 + 3000 + 4000));
  CHECK_EQ(r.board.fault_mask(), 0x02);
  CHECK(r.no_seq_gap());
  size_t n = 0;
  for (size_t i = 0; i < s.size(); ++i) n += s[i].t_us > 300000;
  CHECK(n >= 70);  // the others keep their rate
  r.run_us(1000000);
  std::vector<Frame> d = r.of_type(rp::type::kDiag);
  CHECK_EQ(d.back().u32(40 + 4), 1);  // one fault event on chip 2
  CHECK_EQ(d.back().u16(2), 0);       // its rate is 0
}

TEST(random_bytes_never_stop_the_stream) {
  Rig r;
  r.boot();
  tu::Rng rng(7);
  int zeros = 0;
  for (int i = 0; i < 20000; ++i) {
    uint8_t b = uint8_t(rng.next());
    if (rng.below(50) == 0) b = 0;
    zeros += b == 0;
    r.feed_byte(b);
    if (i % 40 == 0) r.run_us(500);
  }
  r.feed_byte(0);
  r.run_us(1100000);
  std::vector<Frame> s = r.of_type(rp::type::kSample);
  CHECK(s.size() > 100);
  CHECK(r.no_seq_gap());
  CHECK_EQ(r.bad_frames, 0);
  CHECK(r.board.streaming());
  std::vector<Frame> nacks = r.of_type(rp::type::kNack);
  CHECK(nacks.size() > 100);
  CHECK(int(nacks.size()) <= zeros + 1);  // at most one answer per packet
  // After the garbage, commands work.
  r.send(rp::type::kPing, 4242);
  CHECK_EQ(r.reply_to(4242).type, rp::type::kAck);
  std::vector<Frame> d = r.of_type(rp::type::kDiag);
  CHECK(d.back().u16(62) > 0);  // rx_errors
}

TEST(overlong_garbage_is_one_nack) {
  Rig r;
  r.boot();
  for (int i = 0; i < 500; ++i) r.feed_byte(0x55);
  r.feed_byte(0);
  std::vector<Frame> nacks = r.of_type(rp::type::kNack);
  CHECK_EQ(nacks.size(), 1);
  CHECK_EQ(nacks[0].u16(0), 0xFFFF);
  CHECK_EQ(nacks[0].p[2], 0xFF);
  CHECK_EQ(nacks[0].p[3], rp::reason::kBadFraming);
  r.send(rp::type::kPing, 1);
  CHECK_EQ(r.reply_to(1).type, rp::type::kAck);
  // A well-formed 24-byte frame with more bytes after it: the board must not act on the
  // prefix it could buffer (which would be a trusted BAD_LENGTH for seq 77), only refuse it all.
  uint8_t payload[13];
  memset(payload, 0x11, sizeof payload);
  uint8_t pkt[64];
  size_t len = tu::command_packet(pkt, rp::type::kPing, 77, payload, sizeof payload);
  CHECK_EQ(len, rp::kMaxCommandPacket);
  r.feed(pkt, len);
  for (int i = 0; i < 10; ++i) r.feed_byte(0x22);
  r.feed_byte(0);
  nacks = r.of_type(rp::type::kNack);
  CHECK_EQ(nacks.size(), 2);
  CHECK_EQ(nacks[1].u16(0), 0xFFFF);
  CHECK_EQ(nacks[1].p[3], rp::reason::kBadFraming);
  CHECK_EQ(r.replies_to(77), 0);
}

TEST(full_tx_queue_drops_samples_visibly_but_never_replies) {
  Rig r;
  r.boot();
  r.drain = false;  // nobody reads the UART
  r.run_us(500000);
  CHECK(!r.board.rx_ready());
  uint8_t pkt[32];
  size_t len = tu::command_packet(pkt, rp::type::kPing, 99);
  // The sketch holds bytes back while !rx_ready(); once the host drains, they are answered.
  r.drain = true;
  r.collect();
  for (size_t i = 0; i < len; ++i) r.feed_byte(pkt[i]);
  r.feed_byte(0);
  r.run_us(100000);
  CHECK_EQ(r.reply_to(99).type, rp::type::kAck);
  // Samples made while the queue was full were numbered and dropped: the host sees the gap.
  CHECK(!r.no_seq_gap());
}

TEST(desync_in_samples_and_diag) {
  Rig r;
  r.boot();
  r.desync_mask = 0x02;
  r.run_us(1000000 + 14000);
  std::vector<Frame> samples = r.of_type(rp::type::kSample);
  CHECK(samples.size() >= 79);
  CHECK_EQ(samples.back().u16(12), uint16_t(rp::status::kDesync) << 4);  // channel 2 only
  std::vector<Frame> diags = r.of_type(rp::type::kDiag);
  const Frame& d = diags.back();
  CHECK(d.u32(71 + 4) >= 79);  // desync of chip 2
  CHECK_EQ(d.u32(71), 0);
  CHECK_EQ(d.u32(71 + 8), 0);
}

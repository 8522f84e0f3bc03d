// Single-producer single-consumer byte ring, safe between the main loop and one ISR on AVR:
// 8-bit indices are read and written in one instruction, and the barrier keeps the data
// stores before the index store.
#pragma once
#include <stdint.h>

namespace rp {

#define RP_BARRIER() __asm__ __volatile__("" ::: "memory")

template <uint16_t N>  // a power of two, at most 256; holds N - 1 bytes
class ByteQueue {
 public:
  static const uint8_t kMask = uint8_t(N - 1);

  ByteQueue() : head_(0), tail_(0) {}

  uint8_t used() const { return uint8_t((head_ - tail_) & kMask); }
  uint8_t space() const { return uint8_t(kMask - used()); }
  bool empty() const { return head_ == tail_; }

  // All or nothing: false (and nothing queued) if the bytes do not fit.
  bool push(const uint8_t* p, uint16_t n) {
    if (n > space()) return false;
    uint8_t h = head_;
    for (uint16_t i = 0; i < n; ++i) buf_[(h + i) & kMask] = p[i];
    RP_BARRIER();
    head_ = uint8_t((h + n) & kMask);
    return true;
  }

  bool push(uint8_t b) { return push(&b, 1); }

  bool pop(uint8_t* b) {
    uint8_t t = tail_;
    if (t == head_) return false;
    *b = buf_[t];
    RP_BARRIER();
    tail_ = uint8_t((t + 1) & kMask);
    return true;
  }

 private:
  volatile uint8_t head_;
  volatile uint8_t tail_;
  uint8_t buf_[N];
};

// The board's output queue: a few frames' worth, drained by the UART at 45-50 kB/s.
typedef ByteQueue<256> TxQueue;

}  // namespace rp

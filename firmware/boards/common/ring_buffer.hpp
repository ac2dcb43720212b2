// A single-producer single-consumer byte queue between an interrupt and the main loop (USART
// RX: the ISR pushes, the main loop pops; TX: the other way round). Lock-free: the producer
// only writes head_, the consumer only writes tail_, both 32-bit atomics, which the Cortex-M4
// loads and stores in one instruction. Pure logic, so the host unit tests build it as is.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>

namespace motorlab::firmware::common {

template <std::size_t N>
class RingBuffer {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "capacity must be a power of two");

 public:
  static constexpr std::size_t kCapacity = N;

  // Producer side. False when full (the byte is not stored).
  bool push(std::uint8_t byte) {
    const std::uint32_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) == N) return false;
    data_[head & kMask] = byte;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  // Producer side: all of data or nothing, so a frame is never queued in part.
  bool pushAll(const std::uint8_t* data, std::size_t size) {
    const std::uint32_t head = head_.load(std::memory_order_relaxed);
    const std::uint32_t used = head - tail_.load(std::memory_order_acquire);
    if (size > N - used) return false;
    for (std::size_t i = 0; i < size; ++i) data_[(head + i) & kMask] = data[i];
    head_.store(head + static_cast<std::uint32_t>(size), std::memory_order_release);
    return true;
  }

  // Consumer side. False when empty.
  bool pop(std::uint8_t& byte) {
    const std::uint32_t tail = tail_.load(std::memory_order_relaxed);
    if (head_.load(std::memory_order_acquire) == tail) return false;
    byte = data_[tail & kMask];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  // Consumer side: up to capacity bytes; returns how many.
  std::size_t popSome(std::uint8_t* out, std::size_t capacity) {
    const std::uint32_t tail = tail_.load(std::memory_order_relaxed);
    const std::uint32_t available = head_.load(std::memory_order_acquire) - tail;
    const std::size_t n = available < capacity ? available : capacity;
    for (std::size_t i = 0; i < n; ++i) out[i] = data_[(tail + i) & kMask];
    tail_.store(tail + static_cast<std::uint32_t>(n), std::memory_order_release);
    return n;
  }

  // Either side: a snapshot, exact for the side that asks about its own end.
  std::size_t size() const {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  bool empty() const { return size() == 0; }

 private:
  static constexpr std::uint32_t kMask = static_cast<std::uint32_t>(N - 1);
  // Free-running indices: their difference is the fill level, also across the 2^32 wrap.
  std::atomic<std::uint32_t> head_{0};
  std::atomic<std::uint32_t> tail_{0};
  std::uint8_t data_[N]{};
};

}  // namespace motorlab::firmware::common

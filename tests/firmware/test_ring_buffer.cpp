// The USART ring buffer (firmware/boards/common/ring_buffer.hpp) on the host: order, capacity,
// all-or-nothing frames, the index wrap, and one producer and one consumer thread at once (the
// ISR and the main loop on the device).
#include <gtest/gtest.h>

#include <cstdint>
#include <thread>
#include <vector>

#include "firmware/boards/common/ring_buffer.hpp"

using motorlab::firmware::common::RingBuffer;

TEST(RingBuffer, FifoOrderAndCapacity) {
  RingBuffer<8> r;
  EXPECT_TRUE(r.empty());
  for (std::uint8_t i = 0; i < 8; ++i) EXPECT_TRUE(r.push(i));
  EXPECT_FALSE(r.push(99));  // full: refused, nothing overwritten
  EXPECT_EQ(r.size(), 8u);
  std::uint8_t b = 0;
  for (std::uint8_t i = 0; i < 8; ++i) {
    ASSERT_TRUE(r.pop(b));
    EXPECT_EQ(b, i);
  }
  EXPECT_FALSE(r.pop(b));
}

TEST(RingBuffer, PushAllIsAllOrNothing) {
  RingBuffer<16> r;
  const std::uint8_t frame[10] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_TRUE(r.pushAll(frame, 10));
  EXPECT_FALSE(r.pushAll(frame, 7));  // 6 free: the frame is not queued in part
  EXPECT_EQ(r.size(), 10u);
  EXPECT_TRUE(r.pushAll(frame, 6));
  std::uint8_t out[32] = {};
  EXPECT_EQ(r.popSome(out, sizeof out), 16u);
  EXPECT_EQ(out[9], 10);
  EXPECT_EQ(out[10], 1);
  EXPECT_EQ(out[15], 6);
}

TEST(RingBuffer, PopSomeStopsAtCapacityAndWrapsTheStorage) {
  RingBuffer<8> r;
  std::uint8_t out[3] = {};
  std::uint8_t next = 0, expect = 0;
  for (int round = 0; round < 100; ++round) {  // many trips round the 8-byte storage
    while (r.push(next)) ++next;
    const std::size_t n = r.popSome(out, sizeof out);
    ASSERT_EQ(n, 3u);
    for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(out[i], expect++);
  }
}

TEST(RingBuffer, OneProducerOneConsumerThread) {
  RingBuffer<64> r;
  constexpr int kBytes = 200000;
  std::thread producer([&] {
    for (int i = 0; i < kBytes;) {
      if (r.push(static_cast<std::uint8_t>(i * 7))) ++i;
    }
  });
  std::vector<std::uint8_t> got;
  got.reserve(kBytes);
  std::uint8_t buf[16];
  while (got.size() < kBytes) {
    const std::size_t n = r.popSome(buf, sizeof buf);
    got.insert(got.end(), buf, buf + n);
  }
  producer.join();
  for (int i = 0; i < kBytes; ++i)
    ASSERT_EQ(got[static_cast<std::size_t>(i)], static_cast<std::uint8_t>(i * 7)) << i;
}

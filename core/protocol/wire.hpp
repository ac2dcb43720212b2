// Explicit little-endian field serialisation: one field at a time, no struct memcpy, so the
// layout is the same on the Cortex-M4 and on any host whatever the compiler's padding.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>

namespace motorlab::protocol {

// Writes fields into a caller buffer; on overflow it stops writing and remembers the failure.
class Writer {
 public:
  Writer(std::uint8_t* buffer, std::size_t capacity) : buf_(buffer), cap_(capacity) {}

  void u8(std::uint8_t v) {
    if (!reserve(1)) return;
    buf_[pos_++] = v;
  }
  void u16(std::uint16_t v) {
    if (!reserve(2)) return;
    buf_[pos_++] = static_cast<std::uint8_t>(v);
    buf_[pos_++] = static_cast<std::uint8_t>(v >> 8);
  }
  void u32(std::uint32_t v) {
    if (!reserve(4)) return;
    for (int i = 0; i < 4; ++i) buf_[pos_++] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void u64(std::uint64_t v) {
    if (!reserve(8)) return;
    for (int i = 0; i < 8; ++i) buf_[pos_++] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void i16(std::int16_t v) { u16(static_cast<std::uint16_t>(v)); }
  void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
  // IEEE-754 binary32, bit pattern preserved (NaN payloads included).
  void f32(float v) { u32(std::bit_cast<std::uint32_t>(v)); }
  void bytes(const std::uint8_t* data, std::size_t n) {
    if (!reserve(n)) return;
    for (std::size_t i = 0; i < n; ++i) buf_[pos_++] = data[i];
  }

  bool ok() const { return !overflow_; }
  std::size_t size() const { return pos_; }

 private:
  bool reserve(std::size_t n) {
    if (overflow_ || cap_ - pos_ < n) {
      overflow_ = true;
      return false;
    }
    return true;
  }

  std::uint8_t* buf_;
  std::size_t cap_;
  std::size_t pos_ = 0;
  bool overflow_ = false;
};

// Reads fields from a payload; reading past the end yields zeros and sets the underflow flag,
// so a decoder checks ok() once at the end instead of after every field.
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  std::uint8_t u8() {
    if (!take(1)) return 0;
    return data_[pos_++];
  }
  std::uint16_t u16() {
    if (!take(2)) return 0;
    const auto v = static_cast<std::uint16_t>(data_[pos_] | (data_[pos_ + 1] << 8));
    pos_ += 2;
    return v;
  }
  std::uint32_t u32() {
    if (!take(4)) return 0;
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | data_[pos_ + static_cast<std::size_t>(i)];
    pos_ += 4;
    return v;
  }
  std::uint64_t u64() {
    if (!take(8)) return 0;
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | data_[pos_ + static_cast<std::size_t>(i)];
    pos_ += 8;
    return v;
  }
  std::int16_t i16() { return static_cast<std::int16_t>(u16()); }
  std::int32_t i32() { return static_cast<std::int32_t>(u32()); }
  float f32() { return std::bit_cast<float>(u32()); }
  void bytes(std::uint8_t* out, std::size_t n) {
    if (!take(n)) return;
    for (std::size_t i = 0; i < n; ++i) out[i] = data_[pos_++];
  }

  bool ok() const { return !underflow_; }
  std::size_t remaining() const { return size_ - pos_; }

 private:
  bool take(std::size_t n) {
    if (underflow_ || size_ - pos_ < n) {
      underflow_ = true;
      return false;
    }
    return true;
  }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  bool underflow_ = false;
};

}  // namespace motorlab::protocol

// USART2 with interrupt-driven ring buffers, shared by the Discovery image (PA2/PA3, the
// ST-LINK virtual COM port) and the QEMU image (QEMU's second serial port). RX: the RXNE
// interrupt moves each byte into rx_ and stamps when the buffer stops being empty; TX: write()
// queues a whole frame into tx_ and the TXE interrupt feeds DR until tx_ is empty. The main
// loop never waits on a flag.
//
// Registers: RM0090 §30.6 (USART_SR, USART_DR, USART_BRR, USART_CR1); base address §2.3 Table 1.
#pragma once

#include <cstddef>
#include <cstdint>

#include "firmware/boards/common/cortex_m4.hpp"
#include "firmware/boards/common/ring_buffer.hpp"

namespace motorlab::firmware::stm32f4 {

inline constexpr std::uint32_t kUsart2Base = 0x40004400;
inline constexpr unsigned kUsart2Irq = 38;  // RM0090 §12.2 Table 61
inline constexpr std::uint32_t kUsartSr = 0x00;
inline constexpr std::uint32_t kUsartDr = 0x04;
inline constexpr std::uint32_t kUsartBrr = 0x08;
inline constexpr std::uint32_t kUsartCr1 = 0x0C;
// USART_SR bits (§30.6.1).
inline constexpr std::uint32_t kSrOre = 1u << 3;   // overrun: a byte was lost
inline constexpr std::uint32_t kSrRxne = 1u << 5;  // a byte is in DR
inline constexpr std::uint32_t kSrTxe = 1u << 7;   // DR can take a byte
// USART_CR1 bits (§30.6.4).
inline constexpr std::uint32_t kCr1Re = 1u << 2;
inline constexpr std::uint32_t kCr1Te = 1u << 3;
inline constexpr std::uint32_t kCr1RxneIe = 1u << 5;
inline constexpr std::uint32_t kCr1TxeIe = 1u << 7;
inline constexpr std::uint32_t kCr1Ue = 1u << 13;

template <std::size_t RxSize, std::size_t TxSize>
class Usart {
 public:
  // brr: the baud rate register value (stm32f4::usartBrr); 0 leaves BRR alone (QEMU does not
  // model the baud rate).
  void start(std::uint32_t brr, std::uint8_t irqPriority) {
    if (brr != 0) reg(kUsartBrr) = brr;
    reg(kUsartCr1) = kCr1Ue | kCr1Te | kCr1Re | kCr1RxneIe;
    cm4::nvicEnable(kUsart2Irq, irqPriority);
  }

  // Up to capacity bytes, and in arrivedUs the time the buffer last stopped being empty: no
  // later than the arrival of the first byte returned (bytes a short read leaves behind keep
  // the older stamp, so a frame is never taken for younger than it is).
  std::size_t read(std::uint8_t* data, std::size_t capacity, std::uint64_t& arrivedUs) {
    cm4::disableIrq();  // the 64-bit stamp and the ring, consistent with the ISR
    arrivedUs = rxSinceUs_;
    const std::size_t n = rx_.popSome(data, capacity);
    cm4::enableIrq();
    return n;
  }
  // All or nothing (hal::Board: a frame is never sent in part). Then primes the transmitter:
  // bytes go straight to DR while TXE is set, and the TXE interrupt sends the rest. On the
  // chip TXE drops after the first byte, so that is the interrupt path; QEMU 7.2 transmits each
  // DR write synchronously, keeps TXE set and raises no TXE interrupt, so there the whole frame
  // leaves here. With interrupts off the ISR cannot pop at the same time (one consumer at a
  // time), nor race this read-modify-write of CR1.
  std::size_t write(const std::uint8_t* data, std::size_t size) {
    if (!tx_.pushAll(data, size)) return 0;
    cm4::disableIrq();
    std::uint8_t byte = 0;
    while ((reg(kUsartSr) & kSrTxe) != 0 && tx_.pop(byte)) reg(kUsartDr) = byte;
    if (!tx_.empty()) cm4::setBits(kUsart2Base + kUsartCr1, kCr1TxeIe);
    cm4::enableIrq();
    return size;
  }
  bool rxEmpty() const { return rx_.empty(); }
  // Bytes lost: overrun in the USART (ORE) or a full receive buffer.
  std::uint32_t rxOverruns() const { return rxOverruns_; }

  // From USART2_IRQHandler; nowUs() reads the board's clock (called only when a byte arrives
  // into an empty buffer).
  template <typename Clock>
  void onInterrupt(Clock&& nowUs) {
    const std::uint32_t sr = reg(kUsartSr);
    if ((sr & (kSrRxne | kSrOre)) != 0) {
      // Reading DR after SR clears RXNE and ORE (§30.6.1).
      const auto byte = static_cast<std::uint8_t>(reg(kUsartDr));
      if (rx_.empty()) rxSinceUs_ = nowUs();
      if ((sr & kSrOre) != 0 || !rx_.push(byte)) rxOverruns_ = rxOverruns_ + 1u;
    }
    if ((sr & kSrTxe) != 0 && (reg(kUsartCr1) & kCr1TxeIe) != 0) {
      std::uint8_t byte = 0;
      if (tx_.pop(byte)) {
        reg(kUsartDr) = byte;
      } else {
        cm4::clearBits(kUsart2Base + kUsartCr1,
                       kCr1TxeIe);  // queue drained: stop the TXE interrupt
      }
    }
  }

 private:
  static volatile std::uint32_t& reg(std::uint32_t offset) {
    return cm4::reg(kUsart2Base + offset);
  }

  common::RingBuffer<RxSize> rx_;
  common::RingBuffer<TxSize> tx_;
  std::uint64_t rxSinceUs_ = 0;  // written by the ISR, read with interrupts off
  volatile std::uint32_t rxOverruns_ = 0;
};

}  // namespace motorlab::firmware::stm32f4

// The board interface: everything firmware/app needs from the hardware, and nothing else.
// One implementation per board (firmware/boards/*): the STM32F407 Discovery registers, the QEMU
// netduinoplus2 (USART + a simulated motor), and the host (the simulated device and the tests).
// The application never touches a register, so the same logic runs on all three.
//
// Threading: firmware/app calls these from its main loop only. Boards that receive serial bytes
// in an interrupt buffer them internally (ring buffers), so read/write never block.
#pragma once

#include <cstddef>
#include <cstdint>

namespace motorlab::hal {

enum class Led : std::uint8_t { kHeartbeat = 0, kActive, kFault, kLink, kCount };

class Board {
 public:
  virtual ~Board() = default;

  // Monotonic device time [µs] since start.
  virtual std::uint64_t timeUs() = 0;
  // A free-running cycle counter (DWT CYCCNT on the M4) and its rate, to time the control
  // step with sub-microsecond resolution.
  virtual std::uint32_t cycleCount() = 0;
  virtual std::uint32_t cyclesPerUs() = 0;

  // H-bridge command [%], -100..100, sign = direction; 0 stops driving.
  virtual void setDuty(float percent) = 0;
  // Quadrature counter on the output shaft (2000 counts/rev); wraps like a 32-bit timer.
  virtual std::int32_t encoderCounts() = 0;
  virtual std::int32_t countsPerRev() = 0;

  // Serial link to the host: non-blocking. read returns the bytes available (up to capacity);
  // write queues what fits and returns how many bytes it took.
  virtual std::size_t serialRead(std::uint8_t* data, std::size_t capacity) = 0;
  virtual std::size_t serialWrite(const std::uint8_t* data, std::size_t size) = 0;

  virtual void kickWatchdog() = 0;
  virtual void setLed(Led led, bool on) = 0;
};

}  // namespace motorlab::hal

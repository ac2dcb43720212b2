// The board interface: everything firmware/app needs from the hardware, and nothing else.
// One implementation per board (firmware/boards/*): the STM32F407 Discovery registers, the QEMU
// netduinoplus2 (USART + a simulated motor), and the host (the simulated device and the tests).
// The application never touches a register, so the same logic runs on all three.
//
// Threading: firmware/app calls these from its main loop only. Boards that receive serial bytes
// in an interrupt buffer them internally (ring buffers), so read/write never block.
//
// The control tick is the board's too, but the main loop reads it (each board's takeTick()
// returns the ticks since the last call, so a missed period is counted, not lost) and hands the
// count to Device::controlStep().
#pragma once

#include <cstddef>
#include <cstdint>

namespace motorlab::hal {

enum class Led : std::uint8_t { kHeartbeat = 0, kActive, kFault, kLink, kCount };

// What the bridge's sensing gave the ADC over the last control period: the mean voltage at the
// current-sense pin (a Hall sensor in the armature lead, a VNH5019's CS, a BTS7960's IS) and at
// the supply divider's pin. What those volts mean in amperes and volts is the sensors' (their
// gain, offset and ratio come with SET_ESTIMATOR); the board only converts.
struct SenseReading {
  float currentVolts = 0.0f;  // [V] at the current-sense pin
  float supplyVolts = 0.0f;   // [V] at the supply divider's pin
  // Some current conversion of the period read the ADC's rail (code 0 or full scale): the mean
  // is then only a bound on the current's (the sensor's range, whatever its gain and zero).
  bool currentClipped = false;
};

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
  // The bridge's enable: off leaves the motor unpowered whatever the duty (the device turns it
  // on only while a run drives the motor).
  virtual void setBridgeEnabled(bool on) = 0;
  // Quadrature counter on the output shaft (2000 counts/rev); wraps like a 32-bit timer.
  virtual std::int32_t encoderCounts() = 0;
  virtual std::int32_t countsPerRev() = 0;
  // The sensing over the control period that just ended: means of conversions spread evenly over
  // it and synchronised with the PWM (a timer-triggered ADC with DMA). False when the board has
  // no such input or it failed; the current estimator then cannot run.
  virtual bool readSense(SenseReading& reading) = 0;

  // Serial link to the host: non-blocking. read returns the bytes available (up to capacity)
  // and in arrivedUs a device time no later than the arrival of the first of them (the board
  // stamps bytes as they come in, so a frame's age does not depend on when the main loop got
  // to it); write queues what fits and returns how many bytes it took.
  virtual std::size_t serialRead(std::uint8_t* data, std::size_t capacity,
                                 std::uint64_t& arrivedUs) = 0;
  virtual std::size_t serialWrite(const std::uint8_t* data, std::size_t size) = 0;
  // Bytes lost before serialRead could return them (UART overrun, receive buffer full).
  virtual std::uint32_t serialRxDropped() = 0;

  virtual void kickWatchdog() = 0;
  virtual void setLed(Led led, bool on) = 0;
};

}  // namespace motorlab::hal

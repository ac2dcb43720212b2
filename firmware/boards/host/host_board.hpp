// The host board: the device logic's hardware on a PC. The motor is core/plant (double), the
// serial port is a pair of byte queues, and the clock is virtual: it advances only when the
// simulation steps, so tests run much faster than real time and are exactly repeatable.
// motorlab-sim and SimLink pace it against the wall clock for real-time use.
//
// Threading: the host side (hostWrite/hostRead) may be called from another thread than the one
// that steps the device; the queues are guarded by a mutex. Everything else belongs to the
// stepping thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <mutex>

#include "core/plant/plant.hpp"
#include "firmware/app/device.hpp"
#include "firmware/hal/board.hpp"

namespace motorlab::firmware {

class HostBoard final : public hal::Board {
 public:
  HostBoard();

  // hal::Board
  std::uint64_t timeUs() override { return nowUs_; }
  std::uint32_t cycleCount() override;
  std::uint32_t cyclesPerUs() override { return 1000; }  // nanoseconds of the host clock
  void setDuty(float percent) override { duty_ = percent; }
  std::int32_t encoderCounts() override { return plant_.encoderCounts(); }
  std::int32_t countsPerRev() override { return plant_.params().countsPerRev; }
  std::size_t serialRead(std::uint8_t* data, std::size_t capacity) override;
  std::size_t serialWrite(const std::uint8_t* data, std::size_t size) override;
  void kickWatchdog() override { ++watchdogKicks_; }
  void setLed(hal::Led led, bool on) override { leds_[static_cast<int>(led)] = on; }

  // The host's end of the serial link.
  void hostWrite(const std::uint8_t* data, std::size_t size);
  std::size_t hostRead(std::uint8_t* data, std::size_t capacity);

  // Advances the motor by dt [µs] with the duty last set, and the clock with it.
  void advance(std::uint64_t dtUs);

  plant::Plant<double>& plant() { return plant_; }
  float duty() const { return duty_; }
  bool led(hal::Led led) const { return leds_[static_cast<int>(led)]; }
  std::uint32_t watchdogKicks() const { return watchdogKicks_; }
  // Bytes the device wrote that the host side has not read yet (a bounded queue, like a UART
  // buffer: when the host stops reading, the device's frames are dropped, not queued forever).
  static constexpr std::size_t kTxCapacity = 64 * 1024;

 private:
  plant::Plant<double> plant_;
  std::uint64_t nowUs_ = 0;
  float duty_ = 0.0f;
  bool leds_[static_cast<int>(hal::Led::kCount)]{};
  std::uint32_t watchdogKicks_ = 0;
  std::mutex mutex_;
  std::deque<std::uint8_t> toDevice_;
  std::deque<std::uint8_t> toHost_;
  std::chrono::steady_clock::time_point epoch_ = std::chrono::steady_clock::now();
};

// The simulated device: the host board with the real device logic on it, stepped in virtual
// time. One control period = poll, control step, then the motor runs for 20 ms on that duty.
class SimulatedDevice {
 public:
  explicit SimulatedDevice(const char* gitHash = "host");

  // Validates and takes new rig parameters (the motor returns to rest). On error nothing changes.
  [[nodiscard]] Status configurePlant(const plant::PlantParams<double>& params);
  // Runs n control periods.
  void step(int periods = 1);
  // Runs until the virtual clock has advanced by at least dtUs.
  void runFor(std::uint64_t dtUs);

  HostBoard& board() { return board_; }
  Device& device() { return device_; }
  std::uint64_t timeUs() { return board_.timeUs(); }

 private:
  HostBoard board_;
  Device device_;
};

}  // namespace motorlab::firmware

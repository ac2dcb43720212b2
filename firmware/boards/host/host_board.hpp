// The host board: the device logic's hardware on a PC. The motor is core/plant (double), the
// serial port is a pair of byte queues, and the clock is virtual: it advances only when the
// simulation runs, so tests run much faster than real time and are exactly repeatable.
// motorlab-sim and SimLink pace it against the wall clock for real-time use.
//
// Threading: the host side (hostWrite/hostRead) may be called from another thread than the one
// that runs the device; the queues are guarded by a mutex and the clock is atomic. Everything
// else belongs to the running thread.
#pragma once

#include <atomic>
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
  std::uint64_t timeUs() override { return nowUs_.load(std::memory_order_relaxed); }
  std::uint32_t cycleCount() override;
  std::uint32_t cyclesPerUs() override { return 1000; }  // nanoseconds of the host clock
  void setDuty(float percent) override { duty_ = percent; }
  void setBridgeEnabled(bool on) override { bridge_ = on; }
  std::int32_t encoderCounts() override { return plant_.encoderCounts(); }
  std::int32_t countsPerRev() override { return plant_.params().countsPerRev; }
  // The plant's ADC codes over the control period that ended at the last tick.
  bool readSense(hal::SenseReading& reading) override;
  std::size_t serialRead(std::uint8_t* data, std::size_t capacity,
                         std::uint64_t& arrivedUs) override;
  std::size_t serialWrite(const std::uint8_t* data, std::size_t size) override;
  std::uint32_t serialRxDropped() override { return 0; }  // the host queue keeps every byte
  // The end of a control step (the device kicks the watchdog when its step is done): applies
  // a stall set by stallNextStep().
  void kickWatchdog() override;
  void setLed(hal::Led led, bool on) override { leds_[static_cast<int>(led)] = on; }

  // The main loop's tick: control periods that began since the last call (ticks at 0, 20 ms,
  // 40 ms, ... of the virtual clock).
  std::uint32_t takeTick();

  // The host's end of the serial link. Bytes are stamped with the device time at which they
  // were written: that is when they arrived.
  void hostWrite(const std::uint8_t* data, std::size_t size);
  std::size_t hostRead(std::uint8_t* data, std::size_t capacity);

  // Advances the motor by dt [µs] with the duty last set, and the clock with it. The ADC's
  // period ends at each control tick.
  void advance(std::uint64_t dtUs);

  // Test hook: the next control step takes dtUs longer, as if its computation had run that
  // long (the clock and the motor run on meanwhile). A step longer than the period must end
  // in FAULT(overrun).
  void stallNextStep(std::uint64_t dtUs) { stallUs_ = dtUs; }
  // Test hook: a board whose current and supply sensing is missing or failed (readSense false).
  void setSenseAvailable(bool on) { senseAvailable_ = on; }

  plant::Plant<double>& plant() { return plant_; }
  float duty() const { return duty_; }
  bool bridgeEnabled() const { return bridge_; }
  bool led(hal::Led led) const { return leds_[static_cast<int>(led)]; }
  std::uint32_t watchdogKicks() const { return watchdogKicks_; }
  // Bytes the device wrote that the host side has not read yet (a bounded queue, like a UART
  // buffer: when the host stops reading, the device's frames are dropped, not queued forever).
  static constexpr std::size_t kTxCapacity = 64 * 1024;

 private:
  struct RxByte {
    std::uint8_t byte;
    std::uint64_t arrivedUs;
  };

  plant::Plant<double> plant_;
  std::atomic<std::uint64_t> nowUs_{0};
  std::uint64_t ticksTaken_ = 0;
  std::uint64_t stallUs_ = 0;
  bool senseAvailable_ = true;
  float duty_ = 0.0f;
  bool bridge_ = false;
  bool leds_[static_cast<int>(hal::Led::kCount)]{};
  std::uint32_t watchdogKicks_ = 0;
  std::mutex mutex_;
  std::deque<RxByte> toDevice_;
  std::deque<std::uint8_t> toHost_;
  std::chrono::steady_clock::time_point epoch_ = std::chrono::steady_clock::now();
};

// The simulated device: the host board with the real device logic on it, run in virtual time
// like the images' main loop: the link is polled every millisecond of device time, and the
// control step runs at each 20 ms tick with the ticks counted since the last one.
class SimulatedDevice {
 public:
  static constexpr std::uint64_t kPollSliceUs = 1000;

  explicit SimulatedDevice(const char* gitHash = "host");

  // Validates and takes new rig parameters (the motor returns to rest), and gives the device the
  // plant's wheel radius and encoder counts as its rig geometry (SET_RIG's), so a plant with
  // another wheel is measured in true metres. Refused while the device drives the motor. On
  // error nothing changes.
  [[nodiscard]] Status configurePlant(const plant::PlantParams<double>& params);
  // Runs n control periods.
  void step(int periods = 1);
  // Runs the device for dtUs of its time (any amount: a host paced by the wall clock runs it
  // as far as the wall clock says, and its writes are stamped to the millisecond).
  void runFor(std::uint64_t dtUs);

  HostBoard& board() { return board_; }
  Device& device() { return device_; }
  std::uint64_t timeUs() { return board_.timeUs(); }

 private:
  HostBoard board_;
  Device device_;
};

// Runs a simulated device as far as a clock says (the wall clock times a time scale, for
// motorlab-sim and SimLink): in whole poll slices, so a host's bytes are stamped to the
// millisecond of device time, but at most maxUsPerTurn per call: after a stall the device must
// not run ahead of the host's heartbeats, which the caller's loop delivers. Time lost that way
// is not repaid.
class DevicePacer {
 public:
  explicit DevicePacer(std::uint64_t maxUsPerTurn) : maxUsPerTurn_(maxUsPerTurn) {}

  // dueUs: device time the clock has paid for since the start; limitUs: the most the caller
  // lets the device run now (SimLink: not far past the host's last write). Returns the device
  // time run.
  std::uint64_t runUntil(SimulatedDevice& sim, double dueUs,
                         std::uint64_t limitUs = UINT64_MAX);
  void restart() { doneUs_ = 0; }

 private:
  std::uint64_t maxUsPerTurn_;
  double doneUs_ = 0;  // device time the clock has paid for and the device ran or lost [µs]
};

}  // namespace motorlab::firmware

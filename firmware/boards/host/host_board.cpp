#include "firmware/boards/host/host_board.hpp"

#include <algorithm>

namespace motorlab::firmware {

HostBoard::HostBoard() { plant_.reset(); }

std::uint32_t HostBoard::cycleCount() {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::steady_clock::now() - epoch_);
  return static_cast<std::uint32_t>(ns.count());  // wraps like a cycle counter
}

std::size_t HostBoard::serialRead(std::uint8_t* data, std::size_t capacity,
                                  std::uint64_t& arrivedUs) {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::size_t n = 0;
  if (!toDevice_.empty()) arrivedUs = toDevice_.front().arrivedUs;
  while (n < capacity && !toDevice_.empty()) {
    data[n++] = toDevice_.front().byte;
    toDevice_.pop_front();
  }
  return n;
}

std::size_t HostBoard::serialWrite(const std::uint8_t* data, std::size_t size) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (toHost_.size() + size > kTxCapacity) return 0;
  toHost_.insert(toHost_.end(), data, data + size);
  return size;
}

void HostBoard::kickWatchdog() {
  ++watchdogKicks_;
  if (stallUs_ != 0) {
    const std::uint64_t stall = stallUs_;
    stallUs_ = 0;
    advance(stall);
  }
}

std::uint32_t HostBoard::takeTick() {
  const std::uint64_t ticks = timeUs() / kControlPeriodUs + 1;  // the tick at t = 0 counts
  const auto n = static_cast<std::uint32_t>(ticks - ticksTaken_);
  ticksTaken_ = ticks;
  return n;
}

void HostBoard::hostWrite(const std::uint8_t* data, std::size_t size) {
  const std::lock_guard<std::mutex> lock(mutex_);
  const std::uint64_t now = timeUs();
  for (std::size_t i = 0; i < size; ++i) toDevice_.push_back(RxByte{data[i], now});
}

std::size_t HostBoard::hostRead(std::uint8_t* data, std::size_t capacity) {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::size_t n = 0;
  while (n < capacity && !toHost_.empty()) {
    data[n++] = toHost_.front();
    toHost_.pop_front();
  }
  return n;
}

bool HostBoard::readSense(hal::SenseReading& reading) {
  if (!senseAvailable_) return false;
  reading.currentVolts = static_cast<float>(plant_.codeVolts(plant_.currentSenseCode()));
  reading.supplyVolts = static_cast<float>(plant_.codeVolts(plant_.supplySenseCode()));
  reading.currentClipped = plant_.currentSenseClipped();
  return true;
}

void HostBoard::advance(std::uint64_t dtUs) {
  constexpr double kPeriodS = static_cast<double>(kControlPeriodUs) * 1e-6;
  plant_.advance(static_cast<double>(bridge_ ? duty_ : 0.0f), static_cast<double>(dtUs) * 1e-6,
                 kPeriodS);
  const std::uint64_t now = nowUs_.fetch_add(dtUs, std::memory_order_relaxed) + dtUs;
  if (now % kControlPeriodUs == 0) plant_.finishSensePeriod();
}

SimulatedDevice::SimulatedDevice(const char* gitHash)
    : device_(board_, DeviceIdentity{protocol::Board::kHost, gitHash}) {}

Status SimulatedDevice::configurePlant(const plant::PlantParams<double>& params) {
  if (const Status s = plant::validate(params); !s.ok()) return s;
  protocol::SetRig rig;
  rig.wheelRadius = static_cast<float>(params.wheelRadius);
  rig.countsPerRev = static_cast<std::uint32_t>(params.countsPerRev);  // > 0: validated
  rig.currentGain = static_cast<float>(params.currentSenseGain);
  rig.currentOffset = static_cast<float>(params.currentSenseOffset);
  rig.supplyRatio = static_cast<float>(params.supplySenseRatio);
  // The device must be able to measure this plant: its rig within what SET_RIG takes.
  if (const protocol::FieldError e = protocol::check(rig, protocol::kDeviceLimits); !e.ok()) {
    return Status::fail(ErrorCode::kInvalidArgument,
                        "plant: wheelRadius must be in (0.005, 2] m, countsPerRev in [1, 1048576], "
                        "currentSenseGain > 0 and supplySenseRatio in (0, 1] (what SET_RIG takes)");
  }
  if (device_.mode() != protocol::Mode::kIdle) {
    return Status::fail(ErrorCode::kInvalidArgument, "plant: the device is driving the motor");
  }
  if (const Status s = board_.plant().configure(params); !s.ok()) return s;
  // The device starts measuring in this plant's geometry and with its sensors' nominal constants
  // (core/sim's SenseScale::nominal), as a firmware set up for that rig would; a host may still
  // send another SET_RIG (and mis-scale, as on a real rig).
  return device_.configureRig(rig).ok()
             ? Status::success()
             : Status::fail(ErrorCode::kInvalidArgument, "plant: the device refused its rig");
}

void SimulatedDevice::step(int periods) {
  runFor(static_cast<std::uint64_t>(periods) * kControlPeriodUs);
}

void SimulatedDevice::runFor(std::uint64_t dtUs) {
  // The device's time in [start, end): a tick at `end` belongs to the next call.
  const std::uint64_t end = board_.timeUs() + dtUs;
  while (board_.timeUs() < end) {
    device_.poll();
    if (const std::uint32_t ticks = board_.takeTick(); ticks != 0) device_.controlStep(ticks);
    const std::uint64_t now = board_.timeUs();  // a stalled step may have run past `end`
    if (now >= end) break;
    const std::uint64_t nextTick = (now / kControlPeriodUs + 1) * kControlPeriodUs;
    board_.advance(std::min({end, nextTick, now + kPollSliceUs}) - now);
  }
}

std::uint64_t DevicePacer::runUntil(SimulatedDevice& sim, double dueUs, std::uint64_t limitUs) {
  constexpr std::uint64_t kSlice = SimulatedDevice::kPollSliceUs;
  const double owed = dueUs - doneUs_;
  if (owed < static_cast<double>(kSlice)) return 0;
  const std::uint64_t owedWhole = static_cast<std::uint64_t>(owed) / kSlice * kSlice;
  const std::uint64_t run = std::min({owedWhole, maxUsPerTurn_, limitUs / kSlice * kSlice});
  if (run > 0) sim.runFor(run);
  // Time the device could not run (a stalled loop, a late host) is not repaid.
  doneUs_ = run < owedWhole ? dueUs : doneUs_ + static_cast<double>(run);
  return run;
}

}  // namespace motorlab::firmware

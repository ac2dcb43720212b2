#include "firmware/boards/host/host_board.hpp"

namespace motorlab::firmware {

HostBoard::HostBoard() { plant_.reset(); }

std::uint32_t HostBoard::cycleCount() {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::steady_clock::now() - epoch_);
  return static_cast<std::uint32_t>(ns.count());  // wraps like a cycle counter
}

std::size_t HostBoard::serialRead(std::uint8_t* data, std::size_t capacity) {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::size_t n = 0;
  while (n < capacity && !toDevice_.empty()) {
    data[n++] = toDevice_.front();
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

void HostBoard::hostWrite(const std::uint8_t* data, std::size_t size) {
  const std::lock_guard<std::mutex> lock(mutex_);
  toDevice_.insert(toDevice_.end(), data, data + size);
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

void HostBoard::advance(std::uint64_t dtUs) {
  plant_.step(static_cast<double>(duty_), static_cast<double>(dtUs) * 1e-6);
  nowUs_ += dtUs;
}

SimulatedDevice::SimulatedDevice(const char* gitHash)
    : device_(board_, DeviceIdentity{protocol::Board::kHost, gitHash}) {}

Status SimulatedDevice::configurePlant(const plant::PlantParams<double>& params) {
  return board_.plant().configure(params);
}

void SimulatedDevice::step(int periods) {
  for (int i = 0; i < periods; ++i) {
    device_.poll();
    device_.controlStep();
    board_.advance(kControlPeriodUs);
  }
}

void SimulatedDevice::runFor(std::uint64_t dtUs) {
  const std::uint64_t end = board_.timeUs() + dtUs;
  while (board_.timeUs() < end) step();
}

}  // namespace motorlab::firmware

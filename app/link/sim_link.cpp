#include "app/link/sim_link.hpp"

#include <algorithm>
#include <cmath>

#include "firmware/boards/host/host_board.hpp"

namespace motorlab::app {

namespace {
// The device may run at most this much of its time (100 ms, a third of its link timeout) per
// turn of the event loop, so the host's heartbeats, sent from the same loop, always reach it in
// time.
constexpr std::uint64_t kMaxUsPerTurn = 100000;
// Nor may it run more than this past the host's last write (1.5 heartbeat periods of device
// time): the device and the host share one thread, so a host that is late (a loaded machine, a
// replot) is a slow host, not a silent one, and the device waits for it instead of stopping on
// link loss. Only the simulated cable (comm lost, drops, corruption) silences the link.
constexpr std::uint64_t kMaxLeadOverHostUs = 150000;
}  // namespace

SimLink::SimLink(QObject* parent)
    : DeviceLink(parent), pacer_(std::make_unique<firmware::DevicePacer>(kMaxUsPerTurn)) {
  pace_.setTimerType(Qt::PreciseTimer);
  connect(&pace_, &QTimer::timeout, this, &SimLink::advance);
}

SimLink::~SimLink() {
  close();
}

void SimLink::setTimeScale(double scale) {
  timeScale_ = std::clamp(scale, 0.05, 200.0);
  // Heartbeat and loss timeout keep their device-time values (100 ms, 1 s).
  setTiming(static_cast<int>(std::lround(100.0 / timeScale_)),
            static_cast<int>(std::lround(1000.0 / timeScale_)));
}

qint64 SimLink::silenceMs() const {
  const double deviceWallMs = static_cast<double>(usRun_ - usAtValidFrame_) * 1e-3 / timeScale_;
  return std::min(DeviceLink::silenceMs(), static_cast<qint64>(deviceWallMs));
}

bool SimLink::openTransport(QString& error) {
  auto sim = std::make_unique<firmware::SimulatedDevice>("sim");
  if (const Status s = sim->configurePlant(params_); !s.ok()) {
    error = QStringLiteral("simulated device: %1").arg(QString::fromLatin1(s.message));
    return false;
  }
  sim_ = std::move(sim);
  delayed_.clear();
  pacer_->restart();
  usRun_ = usAtValidFrame_ = usAtHostWrite_ = 0;
  wall_.start();
  // Often enough that kMaxUsPerTurn keeps up with the time scale.
  pace_.start(std::clamp(static_cast<int>(100.0 / timeScale_ / 2.0), 1, 5));
  return true;
}

void SimLink::closeTransport() {
  pace_.stop();
  sim_.reset();
  delayed_.clear();
}

QByteArray SimLink::applyFaults(const QByteArray& bytes) {
  if (corruptRate_ <= 0 && dropRate_ <= 0) return bytes;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::uniform_int_distribution<int> bit(0, 7);
  QByteArray out;
  out.reserve(bytes.size());
  for (char c : bytes) {
    if (dropRate_ > 0 && uniform(rng_) < dropRate_) {
      ++faults_.bytesDropped;
      continue;
    }
    if (corruptRate_ > 0 && uniform(rng_) < corruptRate_) {
      c = static_cast<char>(c ^ (1 << bit(rng_)));
      ++faults_.bytesCorrupted;
    }
    out.append(c);
  }
  return out;
}

bool SimLink::writeTransport(const QByteArray& bytes) {
  if (!sim_) return false;
  usAtHostWrite_ = usRun_;  // the host is alive, whatever the cable does with its bytes
  if (commLost_) {
    faults_.bytesHeldByCommLost += static_cast<quint64>(bytes.size());
    return true;  // the cable is "cut": the write succeeds, nothing arrives
  }
  const QByteArray b = applyFaults(bytes);
  sim_->board().hostWrite(reinterpret_cast<const std::uint8_t*>(b.constData()),
                          static_cast<std::size_t>(b.size()));
  return true;
}

void SimLink::advance() {
  if (!sim_) return;
  const std::uint64_t hostLead = usAtHostWrite_ + kMaxLeadOverHostUs;
  usRun_ += pacer_->runUntil(*sim_, static_cast<double>(wall_.nsecsElapsed()) * 1e-3 * timeScale_,
                             hostLead > usRun_ ? hostLead - usRun_ : 0);

  std::uint8_t buffer[4096];
  QByteArray fromDevice;
  for (;;) {
    const std::size_t n = sim_->board().hostRead(buffer, sizeof buffer);
    if (n == 0) break;
    fromDevice.append(reinterpret_cast<const char*>(buffer), static_cast<qsizetype>(n));
  }
  const qint64 now = wall_.elapsed();
  if (!fromDevice.isEmpty()) {
    if (commLost_) {
      faults_.bytesHeldByCommLost += static_cast<quint64>(fromDevice.size());
    } else {
      delayed_.emplace_back(now + delayMs_, applyFaults(fromDevice));
    }
  }
  while (!delayed_.empty() && delayed_.front().first <= now) {
    const QByteArray bytes = std::move(delayed_.front().second);
    delayed_.pop_front();
    if (!bytes.isEmpty()) bytesArrived(bytes);
  }
}

}  // namespace motorlab::app

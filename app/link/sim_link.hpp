// SimLink: the simulated device in-process (firmware/app on the host board, core/plant as the
// motor), behind a DeviceLink. The device's virtual clock is paced by a timer at timeScale
// times real time (1 = real time; tests run faster, and the heartbeat and loss timeout shrink
// by the same factor so liveness means the same in device time). Each turn runs the device as
// far as the wall clock says, to the millisecond of device time, so what the host writes is
// stamped close to when it wrote it, but never more than 150 ms of device time past the host's
// last write: host and device share a thread, so a late host (a loaded machine) slows the
// device down instead of looking like a lost link. Only the fault knobs silence the link.
//
// Fault knobs for tests, as QGroundControl's MockLink has: byte corruption and loss rates in
// both directions, a delay on the device's bytes, and comm-lost (nothing passes either way).
// Counters say what the knobs did.
#pragma once

#include <QByteArray>
#include <QElapsedTimer>
#include <QTimer>
#include <deque>
#include <memory>
#include <random>

#include "app/link/device_link.hpp"
#include "core/plant/plant.hpp"

namespace motorlab::firmware {
class SimulatedDevice;
class DevicePacer;
}  // namespace motorlab::firmware

namespace motorlab::app {

struct SimFaultCounters {
  quint64 bytesCorrupted = 0;
  quint64 bytesDropped = 0;
  quint64 bytesHeldByCommLost = 0;
};

class SimLink final : public DeviceLink {
  Q_OBJECT

 public:
  explicit SimLink(QObject* parent = nullptr);
  ~SimLink() override;

  // Before open(): rig parameters (validated on open) and pacing.
  void setPlantParams(const plant::PlantParams<double>& params) { params_ = params; }
  // The simulated rig (its wheel, encoder and sensors are the device's rig: rigOf).
  const plant::PlantParams<double>& plantParams() const { return params_; }
  void setTimeScale(double scale);
  double timeScale() const { return timeScale_; }

  // Fault knobs, any time.
  void setCorruptionRate(double perByte) { corruptRate_ = perByte; }
  void setDropRate(double perByte) { dropRate_ = perByte; }
  void setDelayMs(int ms) { delayMs_ = ms; }
  void setCommLost(bool lost) { commLost_ = lost; }
  void setFaultSeed(quint32 seed) { rng_.seed(seed); }
  const SimFaultCounters& faultCounters() const { return faults_; }

  // The simulated device itself (valid while open), for tests that check the ground truth.
  firmware::SimulatedDevice* device() { return sim_.get(); }

  QString description() const override { return QStringLiteral("simulated device"); }

 protected:
  bool openTransport(QString& error) override;
  void closeTransport() override;
  bool writeTransport(const QByteArray& bytes) override;
  // Silence counts device time, not wall time: while the host's event loop stalls (a replot, a
  // window grab) the device does not run either, so it sends nothing and is not lost.
  qint64 silenceMs() const override;
  void validFrameArrived() override { usAtValidFrame_ = usRun_; }

 private:
  void advance();
  QByteArray applyFaults(const QByteArray& bytes);

  plant::PlantParams<double> params_{};
  std::unique_ptr<firmware::SimulatedDevice> sim_;
  QTimer pace_;
  QElapsedTimer wall_;
  double timeScale_ = 1.0;
  std::unique_ptr<firmware::DevicePacer> pacer_;
  std::uint64_t usRun_ = 0;           // device time the device really ran [µs]
  std::uint64_t usAtValidFrame_ = 0;  // usRun_ at the last valid frame
  std::uint64_t usAtHostWrite_ = 0;   // usRun_ at the host's last write
  double corruptRate_ = 0, dropRate_ = 0;
  int delayMs_ = 0;
  bool commLost_ = false;
  std::mt19937 rng_{12345};
  std::deque<std::pair<qint64, QByteArray>> delayed_;  // (release time ms, bytes)
  SimFaultCounters faults_;
};

}  // namespace motorlab::app

// The device logic: one implementation for the STM32 firmware, the QEMU image and the simulated
// device (DESIGN.md "One device logic, three boards"). It speaks core/protocol over the board's
// serial link, runs the modes (idle, open-loop duty, excitation, closed loop) and the 50 Hz
// control step (sensorless estimator or Kalman + MPC from core), streams telemetry and keeps
// the motor safe.
//
// Call pattern, from the board's main loop (never from an interrupt):
//   device.poll();                      as often as possible: bytes in, commands applied
//   if (tick) device.controlStep();     once per control period (20 ms)
// Commands are applied in poll(), between control steps, so a retune never lands mid-step.
//
// Safety rules (each has a test in tests/firmware/):
// - STOP is honoured in every state: u = 0, idle, FAULT(estop).
// - No valid frame for 300 ms while the motor is driven: u = 0, idle, FAULT(link lost).
// - The duty is clamped to the MPC's u limits (or +-100 %); the soft position limit stops the run.
// - A SET_MODEL / SET_MPC / SET_ESTIMATOR that fails validation is NACKed with a code and the
//   previous configuration stays in force; a retune keeps the applied input (bumpless).
// - Positions are relative to the start of each run: at START_EXCITATION and at entering closed
//   loop the encoder offset is taken and the estimator restarts from rest.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/estimate/kalman.hpp"
#include "core/estimate/sensorless.hpp"
#include "core/mpc/mpc.hpp"
#include "core/protocol/messages.hpp"
#include "core/protocol/stream_decoder.hpp"
#include "core/signal/excitation.hpp"
#include "core/signal/reference.hpp"
#include "firmware/hal/board.hpp"

namespace motorlab::firmware {

inline constexpr std::uint32_t kControlPeriodUs = 20000;  // 50 Hz, the paper's Ts
inline constexpr float kControlPeriodS = 0.02f;
inline constexpr std::uint64_t kLinkTimeoutUs = 300000;   // device side: stop after 300 ms
inline constexpr std::size_t kSetpointBuffer = 256;       // streamed reference samples
inline constexpr float kWheelRadiusM = 0.13f;
inline constexpr std::uint8_t kFirmwareMajor = 0;
inline constexpr std::uint8_t kFirmwareMinor = 1;
inline constexpr std::uint8_t kFirmwarePatch = 0;

struct DeviceIdentity {
  protocol::Board board = protocol::Board::kUnknown;
  const char* gitHash = "unknown";
};

// Counters a test or the host can read.
struct DeviceCounters {
  std::uint32_t commands = 0;      // frames handled
  std::uint32_t nacks = 0;         // commands refused
  std::uint32_t txDropped = 0;     // frames that did not fit the serial queue
  std::uint32_t controlSteps = 0;
  std::uint32_t linkLossStops = 0;
  std::uint32_t underruns = 0;     // streamed reference samples that had not arrived
};

class Device {
 public:
  using Mpc = mpc::DeviceMpc;
  using Model = Mpc::Model;

  Device(hal::Board& board, const DeviceIdentity& identity);

  void poll();
  void controlStep();

  protocol::Mode mode() const { return mode_; }
  float duty() const { return duty_; }
  const DeviceCounters& counters() const { return counters_; }
  const protocol::LinkCounters& linkCounters() const { return decoder_.counters(); }
  bool hasModel() const { return modelLoaded_; }
  bool hasMpc() const { return mpcLoaded_; }
  const Mpc& controller() const { return mpc_; }
  protocol::FaultCode lastFault() const { return lastFault_; }

 private:
  // Command handlers (protocol::dispatchCommand calls operator() with the decoded message).
  struct Dispatch;
  void handleFrame(const protocol::Frame& frame);
  protocol::Error apply(const protocol::Hello& m);
  protocol::Error apply(const protocol::Heartbeat& m);
  protocol::Error apply(const protocol::Stop& m);
  protocol::Error apply(const protocol::SetMode& m);
  protocol::Error apply(const protocol::SetModel& m);
  protocol::Error apply(const protocol::SetMpc& m);
  protocol::Error apply(const protocol::SetEstimator& m);
  protocol::Error apply(const protocol::StartExcitation& m);
  protocol::Error apply(const protocol::SetReference& m);
  protocol::Error apply(const protocol::SetpointChunk& m);
  protocol::Error apply(const protocol::SetTelemetry& m);
  protocol::Error apply(const protocol::GetInfo& m);

  Status configureMpc(const Model& model, const protocol::SetMpc& m);
  Status configureEstimator(const Model& model, const protocol::SetEstimator& m);
  void beginRun(protocol::Mode mode);
  void stopMotor(protocol::Mode next);
  void fault(protocol::FaultCode code, float value);
  float referenceAt(std::uint32_t index);
  void runClosedLoop(float& u, std::uint16_t& iterations, std::uint16_t& flags);
  void sendTelemetry(protocol::Telemetry& t);  // fills the fields the device state knows

  template <typename M>
  void send(const M& message);
  void nack(const protocol::Frame& f, protocol::Error code, std::uint8_t detail);
  void sendControllerInfo();  // CONTROLLER_INFO of the running MPC

  hal::Board& board_;
  DeviceIdentity identity_;
  protocol::StreamDecoder decoder_;
  std::uint8_t txSeq_ = 0;
  std::uint64_t lastRxUs_ = 0;
  bool linkLostReported_ = false;
  DeviceCounters counters_;
  std::uint8_t lastRejectDetail_ = 0;

  protocol::Mode mode_ = protocol::Mode::kIdle;
  float duty_ = 0.0f;
  float openLoopDuty_ = 0.0f;
  protocol::FaultCode lastFault_ = protocol::FaultCode::kNone;
  std::uint32_t sampleIndex_ = 0;  // control periods since start
  std::uint32_t runStart_ = 0;     // sampleIndex_ at the start of the current run
  std::int32_t countsAtStart_ = 0;
  std::int32_t lastCounts_ = 0;
  float measuredPosition_ = 0.0f;
  float measuredSpeed_ = 0.0f;
  float positionLimit_ = 0.0f;  // [m], 0 = none
  std::uint16_t runFlags_ = 0;  // latched flags of the current run (excitation done, ...)

  // Configuration.
  Model model_{};
  bool modelLoaded_ = false;
  protocol::SetMpc mpcMessage_{};
  bool mpcLoaded_ = false;
  bool preview_ = false;
  protocol::SetEstimator estimatorMessage_{};
  Mpc mpc_;
  estimate::SensorlessEstimator<float, 6, 1, 2> sensorless_;
  estimate::KalmanEstimator<float, 6, 1, 2> kalman_;

  signal::Excitation<float> excitation_;
  signal::ReferenceSpec<float> reference_{};
  bool streamed_ = false;
  std::uint32_t streamTotal_ = 0;
  float setpoints_[kSetpointBuffer]{};
  std::uint32_t streamedUntil_ = 0;  // samples [0, streamedUntil_) have arrived
  float lastSetpoint_ = 0.0f;
  Mpc::PredVector trajectory_;

  std::uint16_t telemetryEvery_ = 1;  // control steps per telemetry frame; 0 = off
  std::uint16_t telemetryCountdown_ = 1;
};

}  // namespace motorlab::firmware

// The device logic: one implementation for the STM32 firmware, the QEMU image and the simulated
// device (DESIGN.md "One device logic, three boards"). It speaks core/protocol over the board's
// serial link, runs the modes (idle, open-loop duty, excitation, closed loop) and the 50 Hz
// control step (the sensorless, Kalman, friction or current estimator + MPC from core), streams
// telemetry and keeps the motor safe.
//
// A closed-loop run with the `current` estimator begins at rest with its calibration
// (estimate::RestCalibration: the current sensor's offset with the bridge off, then R at a small
// duty), flagged kCalibrating in TELEMETRY; the run's sample 0, its reference's t = 0 and its
// encoder zero come after it.
//
// Call pattern, from the board's main loop (never from an interrupt):
//   device.poll();                              as often as possible: bytes in, commands applied
//   if (n = board.takeTick()) device.controlStep(n);   n = ticks since the last step (1 normally)
// Commands are applied in poll(), between control steps, so a retune never lands mid-step. The
// slow work a command brings (the Kalman gain's Riccati iteration, the MPC's setup) happens
// there, when it arrives, before its ACK; never at the start of a run nor in the control step.
//
// Safety (docs/safety.md has the state table; each rule has a test in tests/firmware/):
// - Three states: idle (armed), driving (open loop, excitation, closed loop), latched. Any STOP
//   and any fault latch the device: u = 0, bridge off, the cause kept; SET_MODE other than idle
//   and START_EXCITATION are NACKed kLatched until CLEAR_FAULT arrives with the cause gone (the
//   wheel at rest; the link is back by then, since CLEAR_FAULT came over it).
// - STOP acts on the frame type alone, before any length, payload or repeat check.
// - No valid frame for 300 ms while driving: stopped at the last control tick that precedes
//   the deadline (the frame's arrival stamped by the board + 300 ms) by a guard of two periods
//   for the line's latency, FAULT(link lost).
// - In every driving mode: the encoder position window and the encoder-minus-estimate bound
//   (SET_LIMITS), a finite estimate and a finite duty; an MPC step that fails; a missed or
//   overrun control period. Each has its own FaultCode.
// - Configuration is checked by protocol::check() against this device's limits: a refused
//   SET_MODEL / SET_MPC / SET_ESTIMATOR is NACKed with the field as detail and the previous
//   configuration stays in force; a retune keeps the applied input (bumpless).
// - A frame that repeats one of the last few commands (same seq, same bytes, within
//   kRepeatWindowFrames frames: the host missed the answer and sent it again) is answered
//   again, not executed again.
// - Positions are relative to the start of each run: at a run's start the encoder offset is
//   taken and the estimator restarts from rest.
// - Metres, amperes and volts come from the rig (SET_RIG: wheel radius, encoder counts per
//   revolution, the current sensor's gain and offset, the supply divider's ratio), which starts
//   as the paper's 0.13 m wheel on the board's encoder with the default sensors and changes
//   only at rest.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/estimate/current.hpp"
#include "core/estimate/sensorless.hpp"
#include "core/mpc/mpc.hpp"
#include "core/protocol/core_config.hpp"
#include "core/protocol/messages.hpp"
#include "core/protocol/stream_decoder.hpp"
#include "core/signal/excitation.hpp"
#include "core/signal/reference.hpp"
#include "firmware/app/chosen_estimator.hpp"
#include "firmware/hal/board.hpp"

namespace motorlab::firmware {

inline constexpr std::uint32_t kControlPeriodUs = protocol::kDeviceControlPeriodUs;
inline constexpr float kControlPeriodS = 0.02f;
static_assert(kControlPeriodUs == 20000, "kControlPeriodS must match kControlPeriodUs");
inline constexpr std::uint64_t kLinkTimeoutUs = 300000;  // device side: stopped within 300 ms
// The link-loss stop comes at the last tick that precedes the deadline by at least this much, so
// that the host's last frame is stopped on within 300 ms of its sending: the serial line's
// latency (a USB-serial bridge: up to ~16 ms) and a late tick (an emulator on a loaded host)
// fit in the guard. Stops come 240..260 ms after the last frame's arrival; heartbeats come
// every 100 ms.
inline constexpr std::uint64_t kLinkGuardUs = 2 * kControlPeriodUs;
inline constexpr std::size_t kSetpointBuffer = 256;  // streamed reference samples
// The wheel is at rest (CLEAR_FAULT may re-arm) when the encoder moved by at most one count in
// each of the last kRestPeriods control periods (100 ms).
inline constexpr std::uint32_t kRestPeriods = 5;
// Commands remembered to recognise a repeat (a host resends after a timeout; heartbeats, which
// come between, are not remembered).
inline constexpr std::size_t kRecentFrames = 4;
// A repeat comes within this many frames of the command it repeats (heartbeats counted: 1.6 s
// of them). Older, the same seq and bytes are a new command from a host whose seq has wrapped:
// without the bound, SET_MODE idle 256 frames after an earlier one was answered and dropped.
inline constexpr std::uint32_t kRepeatWindowFrames = 16;
// How far from the estimate a reference is taken at face value [m] (Device::runClosedLoop).
inline constexpr float kMaxReferenceReach = 1000.0f;
inline constexpr std::uint8_t kFirmwareMajor = 0;
inline constexpr std::uint8_t kFirmwareMinor = 2;
inline constexpr std::uint8_t kFirmwarePatch = 0;

struct DeviceIdentity {
  protocol::Board board = protocol::Board::kUnknown;
  const char* gitHash = "unknown";
};

// Counters a test or the host can read.
struct DeviceCounters {
  std::uint32_t commands = 0;    // frames handled
  std::uint32_t nacks = 0;       // commands refused
  std::uint32_t duplicates = 0;  // repeated frames answered again, not executed
  std::uint32_t txDropped = 0;   // frames that did not fit the serial queue
  std::uint32_t controlSteps = 0;
  std::uint32_t missedPeriods = 0;  // ticks that passed without a control step
  std::uint32_t linkLossStops = 0;
  std::uint32_t underruns = 0;      // streamed reference samples that had not arrived
  // Riccati solves run (one per Kalman or current estimator setup tried), all in poll().
  std::uint32_t kalmanDesigns = 0;
};

class Device {
 public:
  using Mpc = mpc::DeviceMpc;
  using Model = Mpc::Model;

  Device(hal::Board& board, const DeviceIdentity& identity);

  void poll();
  // One control step; periods = control ticks since the last step (more than one: a period
  // was missed).
  void controlStep(std::uint32_t periods = 1);

  protocol::Mode mode() const { return mode_; }
  // Why the device is latched; kNone while armed.
  protocol::FaultCode latch() const { return latch_; }
  float duty() const { return duty_; }
  const DeviceCounters& counters() const { return counters_; }
  const protocol::LinkCounters& linkCounters() const { return decoder_.counters(); }
  bool hasModel() const { return modelLoaded_; }
  bool hasMpc() const { return mpcLoaded_; }
  const Mpc& controller() const { return mpc_; }
  const ChosenEstimator& estimator() const { return chosen_; }  // kSensorless: the paper's
  const protocol::SetLimits& limits() const { return limits_; }
  // The rig in force (HELLO_ACK reports it).
  const protocol::SetRig& rig() const { return rig_; }
  // Takes a rig, as SET_RIG does: refused (kWrongMode) while driving, or out of range (the field
  // named); the last good one stays. The simulated device sets its plant's this way.
  [[nodiscard]] protocol::FieldError configureRig(const protocol::SetRig& rig);

  // The link's silence that stops the motor: kLinkTimeoutUs of the device's own time. A host
  // that runs the simulated device faster than real time (motorlab-sim --time-scale) scales it
  // by the time scale, so silence counts in wall time as its clients' heartbeats do.
  void setLinkTimeoutUs(std::uint64_t us) { linkTimeoutUs_ = us; }

 private:
  // The answer to a command: kOk (ACK), or a NACK code and its detail.
  struct Answer {
    protocol::Error code = protocol::Error::kOk;
    std::uint8_t detail = 0;
  };
  struct Dispatch;
  void handleFrame(const protocol::Frame& frame, std::uint64_t arrivedUs);
  void answer(const protocol::Frame& frame, const Answer& a);
  Answer apply(const protocol::Hello& m);
  Answer apply(const protocol::Heartbeat& m);
  Answer apply(const protocol::Stop& m);
  Answer apply(const protocol::SetMode& m);
  Answer apply(const protocol::SetModel& m);
  Answer apply(const protocol::SetMpc& m);
  Answer apply(const protocol::SetEstimator& m);
  Answer apply(const protocol::StartExcitation& m);
  Answer apply(const protocol::SetReference& m);
  Answer apply(const protocol::SetpointChunk& m);
  Answer apply(const protocol::SetTelemetry& m);
  Answer apply(const protocol::GetInfo& m);
  Answer apply(const protocol::ClearFault& m);
  Answer apply(const protocol::SetLimits& m);
  Answer apply(const protocol::SetRig& m);

  bool driving() const { return mode_ != protocol::Mode::kIdle; }
  bool atRest() const { return stillPeriods_ >= kRestPeriods; }
  // kLatched while latched, else kOk: motion commands ask first.
  Answer motionAllowed() const;
  Status configureMpc(const Model& model, const protocol::SetMpc& m);
  Status configureEstimator(const Model& model, const protocol::SetEstimator& m);
  void beginRun(protocol::Mode mode);
  void stopMotor();
  void estop();
  void fault(protocol::FaultCode code, float value);
  // Of the next step; 0 while the run calibrates.
  std::uint32_t runSample() const { return calibrating_ ? 0u : sampleIndex_ - runStart_; }
  // Sample 0 of a run is the step with sampleIndex_ firstSample: the encoder's zero is taken
  // now and the MPC starts from rest.
  void startRunClock(std::uint32_t firstSample);
  float referenceAt(std::uint32_t index);
  const Mpc::OutputVector& estimate() const;
  const Mpc::StateVector& estimateDelta() const;  // the chosen estimator's x(k) - x(k-1)
  void runClosedLoop(float& u, std::uint16_t& iterations, std::uint16_t& flags);
  void runCalibration(float& u);
  void checkLimits(std::uint16_t& flags);
  void sendTelemetry(protocol::Telemetry& t);  // fills the fields the device state knows
  void sendHelloAck();
  void sendLinkCounters();

  template <typename M>
  void send(const M& message);
  void sendControllerInfo();  // CONTROLLER_INFO of the running MPC

  hal::Board& board_;
  DeviceIdentity identity_;
  protocol::StreamDecoder decoder_;
  std::uint8_t txSeq_ = 0;
  std::uint64_t lastRxUs_ = 0;  // arrival of the last valid frame (the board's stamp)
  std::uint64_t linkTimeoutUs_ = kLinkTimeoutUs;
  DeviceCounters counters_;
  // The last frames and their answers, to answer a repeat again without executing it.
  struct RecentFrame {
    std::uint16_t crc = 0;
    std::uint8_t seq = 0;
    std::uint32_t received = 0;  // counters_.commands when it came
    Answer answer;
  };
  RecentFrame recent_[kRecentFrames]{};
  std::size_t recentCount_ = 0;  // entries in use (HELLO starts a new session: none)
  std::size_t recentNext_ = 0;
  const RecentFrame* findRecent(std::uint8_t seq, std::uint16_t crc) const;
  void remember(std::uint8_t seq, std::uint16_t crc, const Answer& a);

  protocol::Mode mode_ = protocol::Mode::kIdle;
  protocol::FaultCode latch_ = protocol::FaultCode::kNone;
  float duty_ = 0.0f;
  float openLoopDuty_ = 0.0f;
  std::uint32_t sampleIndex_ = 0;  // control periods since start
  std::uint32_t runStart_ = 0;     // sampleIndex_ at the start of the current run
  std::int32_t countsAtStart_ = 0;
  std::int32_t lastCounts_ = 0;
  std::uint32_t stillPeriods_ = 0;  // consecutive periods the encoder (almost) did not move
  float measuredPosition_ = 0.0f;
  float measuredSpeed_ = 0.0f;
  float current_ = 0.0f;          // [A] the bridge's, over the last period (TELEMETRY)
  float supply_ = 0.0f;           // [V]
  bool currentClipped_ = false;   // the current sensor read the ADC's rail in that period
  protocol::SetLimits limits_{};  // kept across runs
  protocol::SetRig rig_{};        // the wheel, encoder and sensors, kept across runs
  float metresPerCount_ = 0.0f;   // [m] 2π r / counts per revolution, of rig_
  float excitationLimit_ = 0.0f;  // [m] the current excitation's own |x| limit, 0 = none
  std::uint16_t runFlags_ = 0;    // latched flags of the current run (excitation done, ...)
  std::uint64_t stepStartUs_ = 0;

  // Configuration.
  Model model_{};
  bool modelLoaded_ = false;
  protocol::SetMpc mpcMessage_{};
  bool mpcLoaded_ = false;
  bool preview_ = false;
  protocol::SetEstimator estimatorMessage_{};
  Mpc mpc_;
  estimate::SensorlessEstimator<float, 6, 1, 2> sensorless_;  // always ready: the fallback
  ChosenEstimator chosen_;  // SET_ESTIMATOR's kalman, friction or current
  estimate::RestCalibration<ChosenEstimator::Current> calibration_;
  bool calibrating_ = false;  // a closed-loop run of `current` calibrates at rest first

  signal::Excitation<float> excitation_;
  signal::ReferenceSpec<float> reference_{};
  // Streamed reference: sample i of the stream is run sample streamStart_ + i.
  bool streamed_ = false;
  std::uint32_t streamStart_ = 0;
  std::uint32_t streamTotal_ = 0;
  float setpoints_[kSetpointBuffer]{};
  std::uint32_t streamedUntil_ = 0;  // stream samples [0, streamedUntil_) have arrived
  float streamHold_ = 0.0f;          // the reference before the first sample arrived
  Mpc::PredVector trajectory_;

  std::uint32_t telemetryEvery_ = 1;  // control steps per telemetry frame; 0 = off
  std::uint32_t telemetryCountdown_ = 1;
};

}  // namespace motorlab::firmware

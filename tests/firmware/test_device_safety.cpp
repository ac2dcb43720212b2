// The device's safety state machine on the host board (docs/safety.md): every STOP and every
// fault latches; motion is refused until CLEAR_FAULT once the cause has gone; STOP acts on its
// type alone; the limits hold in every mode that drives the motor; the control period is
// guarded; the link-loss stop comes within 300 ms of the last frame; slow work stays out of the
// run start; repeats are answered, not executed twice.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "app/sim/host_board_client.hpp"
#include "core/signal/excitation.hpp"
#include "rig_model.hpp"

namespace fw = motorlab::firmware;
namespace proto = motorlab::protocol;
using DeviceClient = motorlab::app::HostBoardClient;

namespace {

struct SafetyTest : ::testing::Test {
  std::unique_ptr<fw::SimulatedDevice> sim = std::make_unique<fw::SimulatedDevice>();
  DeviceClient host{*sim};

  void TearDown() override { EXPECT_EQ(host.protocolErrors, 0); }

  static proto::SetMode openLoop(float duty) { return {proto::Mode::kOpenLoop, duty}; }
  static proto::SetMode closedLoop() { return {proto::Mode::kClosedLoop, 0.0f}; }
  static proto::StartExcitation excitation() {
    proto::StartExcitation ex;
    ex.duration = 20.0f;
    ex.minAmplitude = 30.0f;
    ex.amplitude = 50.0f;
    return ex;
  }

  void loadRigController() {
    ASSERT_TRUE(host.command(motorlab::test::toSetModel(motorlab::test::rigLinearModel())));
    ASSERT_TRUE(host.command(proto::SetMpc{}));  // Table 1
  }
  void startStep(float amplitude = 2.0f) {
    proto::SetReference ref;
    ref.amplitude = amplitude;
    ASSERT_TRUE(host.command(ref));
    ASSERT_TRUE(host.command(closedLoop()));
  }
  // Runs until the device sends a FAULT (with heartbeats), at most maxPeriods.
  bool runUntilFault(int maxPeriods) {
    const std::size_t before = host.faults.size();
    for (int i = 0; i < maxPeriods && host.faults.size() == before; ++i) host.run(1, i % 5 == 0);
    return host.faults.size() > before;
  }
  // The latch holds: u = 0, bridge off, every motion command NACKed kLatched with the cause;
  // then the wheel comes to rest and CLEAR_FAULT re-arms.
  void expectLatchedThenCleared(proto::FaultCode cause) {
    EXPECT_EQ(sim->device().latch(), cause) << proto::faultName(cause);
    EXPECT_EQ(sim->device().mode(), proto::Mode::kIdle);
    EXPECT_EQ(sim->board().duty(), 0.0f);
    EXPECT_FALSE(sim->board().bridgeEnabled());
    host.run(2);
    EXPECT_NE(host.telemetry.back().statusFlags & proto::flags::kLatched, 0);
    EXPECT_EQ(host.telemetry.back().latch, cause);
    for (int which = 0; which < 4; ++which) {
      bool accepted = true;
      if (which == 0) accepted = host.command(openLoop(20.0f));
      if (which == 1) accepted = host.command(excitation());
      if (which == 2) accepted = host.command(closedLoop());
      // SET_MODE's excitation, which is never taken (START_EXCITATION is), says latched first.
      if (which == 3) accepted = host.command(proto::SetMode{proto::Mode::kExcitation, 0.0f});
      EXPECT_FALSE(accepted) << "motion command " << which;
      EXPECT_EQ(host.lastNack().code, proto::Error::kLatched);
      EXPECT_EQ(host.lastNack().detail, static_cast<std::uint8_t>(cause));
    }
    EXPECT_EQ(sim->board().duty(), 0.0f);
    host.run(100);  // the wheel comes to rest
    EXPECT_TRUE(host.command(proto::ClearFault{}));
    EXPECT_EQ(sim->device().latch(), proto::FaultCode::kNone);
    EXPECT_TRUE(host.command(openLoop(10.0f)));  // armed again
    EXPECT_TRUE(host.command(proto::SetMode{}));
  }
};

// The rig's linear model at 20 ms with B scaled: an estimate that reaches inf in one sample.
proto::SetModel overflowingModel() {
  proto::SetModel m = motorlab::test::toSetModel(motorlab::test::rigLinearModel());
  for (std::size_t i = 0; i < m.nx; ++i) m.b[i] = m.b[i] != 0.0f ? 3e38f : 0.0f;
  return m;
}

}  // namespace

// ---- The latch ----------------------------------------------------------------------------

TEST_F(SafetyTest, StopLatchesInEveryStateAndMotionIsRefusedUntilClearFault) {
  loadRigController();
  // From idle, open loop, excitation and closed loop alike.
  for (int state = 0; state < 4; ++state) {
    if (state == 1) {
      ASSERT_TRUE(host.command(openLoop(40.0f)));
    }
    if (state == 2) {
      ASSERT_TRUE(host.command(excitation()));
    }
    if (state == 3) {
      startStep();
    }
    host.run(10);
    EXPECT_TRUE(host.command(proto::Stop{}));
    EXPECT_EQ(host.faults.back().code, proto::FaultCode::kEstop);
    expectLatchedThenCleared(proto::FaultCode::kEstop);
  }
}

TEST_F(SafetyTest, LatchedDeviceTakesConfigurationAndTellsItsLatchInHelloAck) {
  ASSERT_TRUE(host.command(openLoop(40.0f)));
  host.run(5);
  ASSERT_TRUE(host.command(proto::Stop{}));
  // Configuration and information are accepted while latched; idle is a no-op.
  EXPECT_TRUE(host.command(motorlab::test::toSetModel(motorlab::test::rigLinearModel())));
  EXPECT_TRUE(host.command(proto::SetMpc{}));
  EXPECT_TRUE(host.command(proto::SetEstimator{}));
  EXPECT_TRUE(host.command(proto::SetLimits{1.0f, 0.0f}));
  EXPECT_TRUE(host.command(proto::SetReference{}));
  EXPECT_TRUE(host.command(proto::SetMode{}));
  host.send(proto::GetInfo{});
  host.run(1);
  ASSERT_FALSE(host.hellos.empty());
  EXPECT_EQ(host.hellos.back().latch, proto::FaultCode::kEstop);
  // CLEAR_FAULT while the wheel still coasts: the cause has not gone.
  EXPECT_GT(std::abs(sim->board().plant().speed()), 0.1);
  EXPECT_FALSE(host.command(proto::ClearFault{}));
  EXPECT_EQ(host.lastNack().code, proto::Error::kFaultActive);
  EXPECT_EQ(host.lastNack().detail, static_cast<std::uint8_t>(proto::FaultCode::kEstop));
  host.run(100);
  EXPECT_TRUE(host.command(proto::ClearFault{}));
  EXPECT_TRUE(host.command(proto::ClearFault{}));  // nothing latched: ACKed, a no-op
  host.send(proto::GetInfo{});
  host.run(1);
  EXPECT_EQ(host.hellos.back().latch, proto::FaultCode::kNone);
}

TEST_F(SafetyTest, StopWithAPayloadStillStops) {
  ASSERT_TRUE(host.command(openLoop(50.0f)));
  host.run(10);
  ASSERT_EQ(sim->board().duty(), 50.0f);
  const std::uint8_t stray[3] = {0xAA, 0x01, 0x02};
  const std::uint8_t seq = host.sendRaw(proto::MessageType::kStop, stray, sizeof stray);
  host.run(1, /*heartbeats=*/false);
  EXPECT_EQ(sim->board().duty(), 0.0f);
  EXPECT_EQ(sim->device().latch(), proto::FaultCode::kEstop);
  ASSERT_FALSE(host.acks.empty());
  EXPECT_EQ(host.acks.back().seq, seq);  // acted on and acknowledged, not NACKed for its length
  EXPECT_TRUE(host.nacks.empty());
}

TEST_F(SafetyTest, ARepeatedFrameIsAnsweredAgainButNotExecutedAgain) {
  proto::StartExcitation ex = excitation();
  ex.duration = 2.0f;  // 100 samples
  const std::uint8_t seq = host.send(ex);
  const std::vector<std::uint8_t> original = host.lastFrame;
  host.run(30);  // heartbeats go on meanwhile
  // The same bytes, the same seq: the host missed our ACK and sends it again.
  sim->board().hostWrite(original.data(), original.size());
  host.run(80);
  // Both answered...
  int acked = 0;
  for (const auto& a : host.acks) acked += a.seq == seq ? 1 : 0;
  EXPECT_EQ(acked, 2);
  EXPECT_EQ(sim->device().counters().duplicates, 1u);
  // ... but the excitation ran once: 100 samples, the seed's sequence, not restarted at 30.
  motorlab::signal::Excitation<float> expected;
  ASSERT_TRUE(expected.reset(proto::excitationSpecFrom(ex, 0.02f)).ok());
  int samples = 0;
  for (const auto& t : host.telemetry) {
    if (t.mode != proto::Mode::kExcitation) continue;
    ASSERT_EQ(t.u, expected.next()) << samples;
    ++samples;
  }
  EXPECT_EQ(samples, 100);
  EXPECT_EQ(sim->device().mode(), proto::Mode::kIdle);
  // A new frame with the same content (a new seq) is a new command and is executed.
  EXPECT_TRUE(host.command(openLoop(10.0f)));
  EXPECT_TRUE(host.command(openLoop(10.0f)));
  EXPECT_EQ(sim->device().counters().duplicates, 1u);
}

TEST_F(SafetyTest, TheSameBytesAfterTheHostsSeqWrappedAreANewCommand) {
  // GIVEN SET_MODE idle, then open loop at 30 %: two of the device's last four commands
  const std::uint8_t idleSeq = host.send(proto::SetMode{});
  const std::vector<std::uint8_t> idle = host.lastFrame;
  host.run(1);
  ASSERT_TRUE(host.command(openLoop(30.0f)));
  // WHEN heartbeats bring the host's seq round to the idle frame's again and it sends SET_MODE
  // idle, byte for byte the first one
  while (host.seq != idleSeq) {
    host.send(proto::Heartbeat{});
    host.run(1, false);
  }
  ASSERT_EQ(host.send(proto::SetMode{}), idleSeq);
  ASSERT_EQ(host.lastFrame, idle);
  host.run(2);
  // THEN it is executed: the motor stops, and nothing was counted as a repeat
  EXPECT_EQ(sim->device().mode(), proto::Mode::kIdle);
  EXPECT_EQ(sim->board().duty(), 0.0f);
  EXPECT_EQ(sim->device().counters().duplicates, 0u);
}

TEST_F(SafetyTest, ALimitsWindowIdenticalToAnOldOneIsAppliedAfterTheSeqWrapped) {
  // GIVEN SET_LIMITS 0.5 m, then SET_LIMITS off
  const std::uint8_t windowSeq = host.send(proto::SetLimits{0.5f, 0.0f});
  host.run(1);
  ASSERT_TRUE(host.command(proto::SetLimits{0.0f, 0.0f}));
  // WHEN the seq wraps and the 0.5 m window is sent again, the same bytes
  while (host.seq != windowSeq) {
    host.send(proto::Heartbeat{});
    host.run(1, false);
  }
  ASSERT_TRUE(host.command(proto::SetLimits{0.5f, 0.0f}));
  EXPECT_EQ(sim->device().limits().positionWindow, 0.5f);
  // THEN the window holds: open loop at 30 % trips it at 0.5 m
  ASSERT_TRUE(host.command(openLoop(30.0f)));
  ASSERT_TRUE(runUntilFault(500));
  EXPECT_EQ(host.faults.back().code, proto::FaultCode::kPositionWindow);
  EXPECT_LT(std::abs(host.faults.back().value), 0.6f);
}

TEST_F(SafetyTest, AReferenceFarBeyondTheRigIsDrivenTowardsWithinTheMovesBounds) {
  // GIVEN the rig's model and Table 1 with moves limited to 10 % per sample
  ASSERT_TRUE(host.command(motorlab::test::toSetModel(motorlab::test::rigLinearModel())));
  proto::SetMpc mpc;
  mpc.duMin = -10.0f;
  mpc.duMax = 10.0f;
  ASSERT_TRUE(host.command(mpc));
  for (const float target : {1e9f, -1e30f, 3e38f}) {
    // WHEN a step to a position no rig reaches is run (finite, so the protocol takes it)
    proto::SetReference ref;
    ref.amplitude = target;
    ASSERT_TRUE(host.command(ref));
    const std::size_t first = host.telemetry.size();
    ASSERT_TRUE(host.command(closedLoop()));
    host.run(20);
    // THEN the duty heads for the target, 10 % a sample, and stays at the bound: the float QP
    // lost both its direction and its Δu bound on such errors (-100 % at once for +1e9 m)
    float last = 0.0f;
    int driving = 0;
    for (std::size_t i = first; i < host.telemetry.size(); ++i) {
      const proto::Telemetry& t = host.telemetry[i];
      if (t.mode != proto::Mode::kClosedLoop) continue;
      EXPECT_LE(std::abs(t.u - last), 10.0f + 1e-4f) << target << " sample " << driving;
      EXPECT_GE(t.u * target, 0.0f) << target << " sample " << driving;
      last = t.u;
      ++driving;
    }
    EXPECT_GE(driving, 15);
    EXPECT_EQ(std::abs(last), 100.0f) << target;
    ASSERT_TRUE(host.command(proto::SetMode{}));
    host.run(100);  // at rest again
  }
}

// ---- Each fault kind latches, in every mode that drives the motor ---------------------------

TEST_F(SafetyTest, PositionWindowStopsOpenLoopClosedLoopAndExcitation) {
  loadRigController();
  ASSERT_TRUE(host.command(proto::SetLimits{0.5f, 0.0f}));
  for (int mode = 0; mode < 3; ++mode) {
    if (mode == 0) {
      ASSERT_TRUE(host.command(openLoop(40.0f)));
    }
    if (mode == 1) {
      startStep(2.0f);
    }  // crosses 0.5 m on the way
    if (mode == 2) {
      proto::StartExcitation ex = excitation();
      ex.offset = 40.0f;  // one-sided: the wheel travels
      ex.amplitude = 20.0f;
      ex.minAmplitude = 10.0f;
      ASSERT_TRUE(host.command(ex));
    }
    ASSERT_TRUE(runUntilFault(500)) << "mode " << mode;
    const proto::Fault f = host.faults.back();
    EXPECT_EQ(f.code, proto::FaultCode::kPositionWindow);
    EXPECT_GT(std::abs(f.value), 0.5f);
    EXPECT_LT(std::abs(f.value), 0.6f);  // stopped at the crossing, not later
    expectLatchedThenCleared(proto::FaultCode::kPositionWindow);
    EXPECT_EQ(sim->device().limits().positionWindow, 0.5f);  // kept across runs and clears
  }
  // SET_LIMITS changes only at rest.
  ASSERT_TRUE(host.command(openLoop(10.0f)));
  EXPECT_FALSE(host.command(proto::SetLimits{5.0f, 0.0f}));
  EXPECT_EQ(host.lastNack().code, proto::Error::kWrongMode);
}

TEST_F(SafetyTest, TheExcitationsOwnLimitIsThePositionWindowToo) {
  proto::StartExcitation ex = excitation();
  ex.offset = 40.0f;
  ex.amplitude = 20.0f;
  ex.minAmplitude = 10.0f;
  ex.positionLimit = 0.3f;
  ASSERT_TRUE(host.command(ex));
  ASSERT_TRUE(runUntilFault(500));
  EXPECT_EQ(host.faults.back().code, proto::FaultCode::kPositionWindow);
  EXPECT_NEAR(host.faults.back().value, 0.3f, 0.05f);
  expectLatchedThenCleared(proto::FaultCode::kPositionWindow);
}

TEST_F(SafetyTest, EncoderMinusEstimateBoundStopsEveryDrivingMode) {
  // The linear model knows neither the rig's Coulomb friction nor its dead band: the estimate
  // runs ahead of the encoder, in every mode.
  loadRigController();
  ASSERT_TRUE(host.command(proto::SetLimits{0.0f, 0.02f}));
  for (int mode = 0; mode < 3; ++mode) {
    if (mode == 0) {
      ASSERT_TRUE(host.command(openLoop(30.0f)));
    }
    if (mode == 1) {
      startStep(2.0f);
    }
    if (mode == 2) {
      ASSERT_TRUE(host.command(excitation()));
    }
    ASSERT_TRUE(runUntilFault(1500)) << "mode " << mode;
    EXPECT_EQ(host.faults.back().code, proto::FaultCode::kEstimateDivergence) << mode;
    EXPECT_GT(std::abs(host.faults.back().value), 0.02f);
    EXPECT_LT(std::abs(host.faults.back().value), 0.03f);
    expectLatchedThenCleared(proto::FaultCode::kEstimateDivergence);
  }
  // Off (0), the same runs go on.
  ASSERT_TRUE(host.command(proto::SetLimits{0.0f, 0.0f}));
  ASSERT_TRUE(host.command(openLoop(30.0f)));
  EXPECT_FALSE(runUntilFault(200));
}

TEST_F(SafetyTest, ANonFiniteEstimateStops) {
  ASSERT_TRUE(host.command(overflowingModel()));
  ASSERT_TRUE(host.command(proto::SetLimits{0.0f, 1.0f}));  // the estimate is watched
  ASSERT_TRUE(host.command(openLoop(40.0f)));
  ASSERT_TRUE(runUntilFault(10));
  EXPECT_EQ(host.faults.back().code, proto::FaultCode::kEstimateNotFinite);
  expectLatchedThenCleared(proto::FaultCode::kEstimateNotFinite);
}

TEST_F(SafetyTest, AFailedMpcStepStopsWithItsOwnCode) {
  // A step whose offset and height are finite but whose sum overflows float: the MPC step
  // refuses the non-finite reference.
  loadRigController();
  proto::SetReference step;
  step.offset = 2e38f;
  step.amplitude = 2e38f;
  ASSERT_TRUE(host.command(step));
  ASSERT_TRUE(host.command(closedLoop()));  // the first step already fails
  ASSERT_EQ(host.faults.size(), 1u);
  EXPECT_EQ(host.faults.back().code, proto::FaultCode::kSolverFailure);
  EXPECT_EQ(host.faults.back().value, static_cast<float>(motorlab::ErrorCode::kNotFinite));
  expectLatchedThenCleared(proto::FaultCode::kSolverFailure);
}

TEST_F(SafetyTest, ANonFiniteCommandStops) {
  // An unstable model the saturated MPC cannot hold: the estimate grows 1.5x per sample until
  // the controller's products overflow into a NaN duty before the estimate itself does.
  proto::SetModel m;
  m.nx = 1;
  m.ny = 1;
  m.ts = 0.02f;
  m.a[0] = 1.5f;
  m.b[0] = 0.01f;
  m.c[0] = 1.0f;
  ASSERT_TRUE(host.command(m));
  proto::SetMpc mpc;
  mpc.np = 10;  // 1.5^30 would leave H numerically singular in float
  mpc.nc = 2;
  mpc.uMin = -1.0f;
  mpc.uMax = 1.0f;
  ASSERT_TRUE(host.command(mpc));
  startStep(2.0f);
  ASSERT_TRUE(runUntilFault(400));
  EXPECT_EQ(host.faults.back().code, proto::FaultCode::kNonFiniteCommand);
  expectLatchedThenCleared(proto::FaultCode::kNonFiniteCommand);
}

// ---- The control period is guarded ------------------------------------------------------------

TEST_F(SafetyTest, AStepLongerThanThePeriodIsAnOverrunInEveryDrivingMode) {
  loadRigController();
  for (int mode = 0; mode < 3; ++mode) {
    if (mode == 0) {
      ASSERT_TRUE(host.command(openLoop(30.0f)));
    }
    if (mode == 1) {
      ASSERT_TRUE(host.command(excitation()));
    }
    if (mode == 2) {
      startStep();
    }
    host.run(10);
    // A slow step inside the period is no fault...
    sim->board().stallNextStep(15000);
    host.run(2);
    ASSERT_TRUE(host.faults.empty()) << mode;
    // ... one that runs past it is.
    sim->board().stallNextStep(25000);
    host.run(1);
    ASSERT_FALSE(host.faults.empty()) << mode;
    EXPECT_EQ(host.faults.back().code, proto::FaultCode::kOverrun);
    EXPECT_NEAR(host.faults.back().value, 1.25f, 1e-6f);  // the step took 1.25 periods
    expectLatchedThenCleared(proto::FaultCode::kOverrun);
    host.faults.clear();
  }
}

TEST_F(SafetyTest, MissedTicksAreCountedAndStopADrivenMotor) {
  // Idle: counted, nothing to stop.
  sim->board().stallNextStep(65000);  // the next tick comes 3 periods late: 2 missed
  host.run(3);
  EXPECT_EQ(sim->device().counters().missedPeriods, 2u);
  EXPECT_TRUE(host.faults.empty());
  // The sample index counts the periods, not the steps.
  const std::uint32_t before = host.telemetry.back().sampleIndex;
  host.run(1);
  EXPECT_EQ(host.telemetry.back().sampleIndex, before + 1);
  ASSERT_TRUE(host.command(openLoop(30.0f)));
  host.run(5);
  sim->board().stallNextStep(45000);  // over two periods: the step itself and a missed tick
  host.run(2);
  ASSERT_FALSE(host.faults.empty());
  EXPECT_EQ(host.faults.front().code, proto::FaultCode::kOverrun);
  EXPECT_EQ(sim->device().latch(), proto::FaultCode::kOverrun);
}

TEST_F(SafetyTest, TheKalmanGainIsComputedWhenItsCommandArrivesNotAtRunStart) {
  loadRigController();
  proto::SetEstimator kalman;
  kalman.kind = proto::EstimatorKind::kKalman;
  const std::uint32_t before = sim->device().counters().kalmanDesigns;
  ASSERT_TRUE(host.command(kalman));
  EXPECT_EQ(sim->device().counters().kalmanDesigns, before + 1);  // before its ACK
  for (int run = 0; run < 3; ++run) {
    startStep(0.5f);
    host.run(20);
    ASSERT_TRUE(host.command(proto::SetMode{}));
    ASSERT_TRUE(host.command(openLoop(5.0f)));
    host.run(5);
    ASSERT_TRUE(host.command(proto::SetMode{}));
  }
  EXPECT_EQ(sim->device().counters().kalmanDesigns, before + 1);  // no run start iterated again
  // The run still starts from rest: the first closed-loop estimate is 0.
  host.telemetry.clear();
  startStep(0.5f);
  host.run(2);
  for (const auto& t : host.telemetry) {
    if (t.mode == proto::Mode::kClosedLoop) {
      EXPECT_EQ(t.estimatedPosition, 0.0f);
      break;
    }
  }
  // A new model re-designs the gain, once, when it arrives (refused while driving).
  EXPECT_FALSE(host.command(motorlab::test::toSetModel(motorlab::test::rigLinearModel())));
  ASSERT_TRUE(host.command(proto::SetMode{}));
  ASSERT_TRUE(host.command(motorlab::test::toSetModel(motorlab::test::rigLinearModel())));
  EXPECT_EQ(sim->device().counters().kalmanDesigns, before + 2);
}

// ---- Link loss ----------------------------------------------------------------------------------

TEST_F(SafetyTest, LinkLossStopsTheMotorWithin300msOfTheLastFrame) {
  ASSERT_TRUE(host.command(openLoop(40.0f)));
  for (int trial = 0; trial < 5; ++trial) {
    host.run(20 + trial);
    ASSERT_EQ(sim->board().duty(), 40.0f);
    // The last frame, at a time that falls anywhere in a control period.
    sim->runFor(static_cast<std::uint64_t>(trial) * 4000);
    host.send(proto::Heartbeat{});
    const std::uint64_t lastFrameUs = sim->timeUs();
    host.telemetry.clear();
    host.run(25, /*heartbeats=*/false);
    // The first sample with u = 0 (its time is the device's when that step set the duty).
    std::uint64_t stoppedUs = 0;
    for (const auto& t : host.telemetry) {
      if (t.u == 0.0f) {
        stoppedUs = t.timeUs;
        break;
      }
    }
    ASSERT_NE(stoppedUs, 0u);
    EXPECT_EQ(sim->board().duty(), 0.0f);
    const std::uint64_t took = stoppedUs - lastFrameUs;
    EXPECT_LE(took, 300000u) << "trial " << trial;
    // At the last tick one guard period before the deadline: not earlier than that.
    EXPECT_GT(took, 300000u - fw::kControlPeriodUs - fw::kLinkGuardUs) << "trial " << trial;
    host.drain();
    EXPECT_EQ(host.faults.back().code, proto::FaultCode::kLinkLost);
    EXPECT_LE(host.faults.back().value, 300.0f);  // [ms] silent when it stopped
    EXPECT_EQ(sim->device().counters().linkLossStops, static_cast<std::uint32_t>(trial + 1));
    // The link is back: CLEAR_FAULT re-arms once the wheel is at rest.
    host.run(100);
    ASSERT_TRUE(host.command(proto::ClearFault{}));
    ASSERT_TRUE(host.command(openLoop(40.0f)));
  }
}

// motorlab-sim at 10x stretches the timeout to 3 s of device time (300 ms of wall time): the
// same rule, stopped at the last tick a guard before that deadline.
TEST_F(SafetyTest, AStretchedLinkTimeoutStopsAtItsOwnDeadline) {
  constexpr std::uint64_t kTimeoutUs = 10 * fw::kLinkTimeoutUs;
  sim->device().setLinkTimeoutUs(kTimeoutUs);
  ASSERT_TRUE(host.command(openLoop(40.0f)));
  host.send(proto::Heartbeat{});
  const std::uint64_t lastFrameUs = sim->timeUs();
  host.telemetry.clear();
  host.run(100, /*heartbeats=*/false);  // 2 s of silence: still driving
  EXPECT_EQ(sim->board().duty(), 40.0f);
  EXPECT_TRUE(host.faults.empty());
  host.run(60, /*heartbeats=*/false);
  std::uint64_t stoppedUs = 0;
  for (const auto& t : host.telemetry) {
    if (t.u == 0.0f) {
      stoppedUs = t.timeUs;
      break;
    }
  }
  ASSERT_NE(stoppedUs, 0u);
  EXPECT_LE(stoppedUs - lastFrameUs, kTimeoutUs);
  EXPECT_GT(stoppedUs - lastFrameUs, kTimeoutUs - fw::kControlPeriodUs - fw::kLinkGuardUs);
  host.drain();
  ASSERT_FALSE(host.faults.empty());
  EXPECT_EQ(host.faults.back().code, proto::FaultCode::kLinkLost);
}

TEST_F(SafetyTest, ASilentLinkWhileIdleDoesNotLatch) {
  host.run(50, /*heartbeats=*/false);
  EXPECT_EQ(sim->device().latch(), proto::FaultCode::kNone);
  EXPECT_NE(host.telemetry.back().statusFlags & proto::flags::kLinkLost, 0);  // but says so
  EXPECT_TRUE(host.command(openLoop(10.0f)));
}

// ---- The rest of what a foreign client found -------------------------------------------------

TEST_F(SafetyTest, HelloWithAnotherVersionGetsTheDevicesOwnHelloAck) {
  host.send(proto::Hello{static_cast<std::uint16_t>(proto::kProtocolVersion + 5)});
  host.run(1);
  ASSERT_EQ(host.hellos.size(), 1u);
  EXPECT_EQ(host.hellos[0].protocolVersion, proto::kProtocolVersion);
  EXPECT_TRUE(host.nacks.empty());
}

TEST_F(SafetyTest, TelemetryDecimationDoesNotWrapSixteenBits) {
  // 25 Hz (every 2nd period) x decimation 32769 = 65538 periods between frames: 2 in 16 bits.
  ASSERT_TRUE(host.command(proto::SetTelemetry{25, 32769}));
  const std::size_t before = host.telemetry.size();
  host.run(200);
  EXPECT_EQ(host.telemetry.size(), before);
  // Sane settings still work: 10 Hz x 2 = every 10th period.
  ASSERT_TRUE(host.command(proto::SetTelemetry{10, 2}));
  host.telemetry.clear();
  host.run(100);
  EXPECT_EQ(host.telemetry.size(), 10u);
}

TEST_F(SafetyTest, AStreamedReferenceStartsMidRunFromTheCurrentSample) {
  loadRigController();
  startStep(1.0f);
  host.run(200);  // settled on 1 m
  ASSERT_NEAR(host.telemetry.back().reference, 1.0f, 1e-6f);
  proto::SetReference streamed;
  streamed.kind = proto::ReferenceKind::kStreamed;
  streamed.totalSamples = 150;
  ASSERT_TRUE(host.command(streamed));
  host.run(3);  // no sample yet: the reference holds 1 m, not 0
  EXPECT_NEAR(host.telemetry.back().reference, 1.0f, 1e-6f);
  // Sample i of the stream = 1 m + i mm; sent from 0 although the run is at sample ~200.
  for (std::uint32_t start = 0; start < 150; start += 50) {
    proto::SetpointChunk c;
    c.startIndex = start;
    c.count = 50;
    for (std::uint32_t i = 0; i < 50; ++i)
      c.samples[i] = 1.0f + 0.001f * static_cast<float>(start + i);
    ASSERT_TRUE(host.command(c)) << start;
  }
  host.telemetry.clear();
  host.run(200);
  // The reference ramps through the stream and holds its last sample: never 0.
  float lowest = 10.0f, highest = 0.0f;
  for (const auto& t : host.telemetry) {
    lowest = std::min(lowest, t.reference);
    highest = std::max(highest, t.reference);
  }
  EXPECT_GE(lowest, 1.0f);
  EXPECT_NEAR(highest, 1.149f, 1e-5f);
  EXPECT_NEAR(host.telemetry.back().reference, 1.149f, 1e-5f);
  // Only the four samples before the first chunk arrived were missing (and held 1 m).
  EXPECT_EQ(sim->device().counters().underruns, 4u);
  EXPECT_EQ(sim->device().mode(), proto::Mode::kClosedLoop);
}

TEST_F(SafetyTest, TheDeviceReportsItsLinkCountersOnceASecond) {
  host.run(120);  // 2.4 s, a heartbeat every 5 periods
  ASSERT_EQ(host.linkReports.size(), 2u);
  EXPECT_EQ(host.linkReports[0].frames, 10u);  // at the 50th step
  EXPECT_EQ(host.linkReports[1].frames, 20u);
  // A corrupted frame is counted there.
  std::uint8_t frame[proto::kMaxEncodedFrameSize];
  std::size_t n = 0;
  ASSERT_EQ(proto::encodeMessage(proto::Heartbeat{}, 99, frame, sizeof frame, n),
            proto::Error::kOk);
  frame[1] ^= 0x40;
  sim->board().hostWrite(frame, n);
  host.run(60);
  EXPECT_EQ(host.linkReports.back().crcErrors + host.linkReports.back().framingErrors, 1u);
}

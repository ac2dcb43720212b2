// The device logic on the host board, in virtual time: modes, excitation, closed loop, safety.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "app/sim/host_board_client.hpp"
#include "core/mpc/mpc_impl.hpp"
#include "core/signal/excitation.hpp"
#include "rig_model.hpp"

namespace fw = motorlab::firmware;
namespace proto = motorlab::protocol;
using DeviceClient = motorlab::app::HostBoardClient;

namespace {

struct DeviceTest : ::testing::Test {
  std::unique_ptr<fw::SimulatedDevice> sim = std::make_unique<fw::SimulatedDevice>();
  DeviceClient host{*sim};
  void TearDown() override { EXPECT_EQ(host.protocolErrors, 0); }

  void loadController(float r = 0.1f) {
    ASSERT_TRUE(host.command(motorlab::test::toSetModel(motorlab::test::rigLinearModel())));
    proto::SetMpc mpc;  // Table 1: Np 30, Nc 4, R 0.1, weights position 1 / speed 0
    mpc.rWeight = r;
    mpc.duMin = -20.0f;
    mpc.duMax = 20.0f;
    ASSERT_TRUE(host.command(mpc));
  }
  // `current` on DESIGN.md's rig as the identification gives it: R, L, Ke at the wheel, and the
  // friction levels that hold it (2.48 % = 100 x R x tauC / Kt / 24 V).
  static proto::SetEstimator paperRigCurrentEstimator() {
    proto::SetEstimator current;
    current.kind = proto::EstimatorKind::kCurrent;
    current.resistance = 0.6f;
    current.inductance = 1.5e-3f;
    current.backEmf = 0.504f / 0.13f;  // [V per m/s at the wheel]
    current.deadBand = 2.0f;
    current.frictionPositive = 2.48f;
    current.frictionNegative = -2.48f;
    return current;
  }
  void startStep(float amplitude = 2.0f) {
    proto::SetReference ref;
    ref.kind = proto::ReferenceKind::kStep;
    ref.amplitude = amplitude;
    ASSERT_TRUE(host.command(ref));
    proto::SetMode mode;
    mode.mode = proto::Mode::kClosedLoop;
    ASSERT_TRUE(host.command(mode));
  }
};

}  // namespace

TEST_F(DeviceTest, HelloIsAnsweredWithVersionBoardAndLimits) {
  host.send(proto::Hello{});
  host.run(1);
  ASSERT_EQ(host.hellos.size(), 1u);
  const proto::HelloAck& a = host.hellos[0];
  EXPECT_EQ(a.protocolVersion, proto::kProtocolVersion);
  EXPECT_EQ(a.board, proto::Board::kHost);
  EXPECT_EQ(a.maxNx, 6);
  EXPECT_EQ(a.maxNp, 50);
  EXPECT_EQ(a.maxNc, 6);
  EXPECT_EQ(a.controlPeriodUs, 20000u);
  EXPECT_EQ(a.maxIterations, motorlab::protocol::kDeviceMaxIterations);
  EXPECT_EQ(a.latch, proto::FaultCode::kNone);
  EXPECT_EQ(std::string(a.gitHash.data(), 4), "host");
}

TEST_F(DeviceTest, ModeTransitionsAndWhatEachModeRefuses) {
  EXPECT_EQ(sim->device().mode(), proto::Mode::kIdle);
  proto::SetMode closed;
  closed.mode = proto::Mode::kClosedLoop;
  EXPECT_FALSE(host.command(closed));  // no model, no MPC yet
  EXPECT_EQ(host.nacks.back().code, proto::Error::kWrongMode);
  proto::SetMode open;
  open.mode = proto::Mode::kOpenLoop;
  open.duty = 30.0f;
  EXPECT_TRUE(host.command(open));
  host.run(50);
  EXPECT_EQ(sim->device().mode(), proto::Mode::kOpenLoop);
  EXPECT_FLOAT_EQ(sim->board().duty(), 30.0f);
  EXPECT_GT(sim->board().plant().speed(), 1.0);  // the wheel turns
  proto::SetMode idle;
  EXPECT_TRUE(host.command(idle));
  EXPECT_EQ(sim->device().mode(), proto::Mode::kIdle);
  EXPECT_EQ(sim->board().duty(), 0.0f);
  loadController();
  EXPECT_TRUE(host.command(closed));
  EXPECT_EQ(sim->device().mode(), proto::Mode::kClosedLoop);
  EXPECT_FALSE(host.command(motorlab::test::toSetModel(motorlab::test::rigLinearModel())));
  EXPECT_EQ(host.nacks.back().code, proto::Error::kWrongMode);  // no model swap mid-run
}

TEST_F(DeviceTest, ExcitationIsCoreSignalForTheSameSeed) {
  proto::StartExcitation ex;
  ex.kind = proto::ExcitationKind::kRandomPwm;
  ex.seed = 777;
  ex.duration = 10.0f;  // 500 samples
  ex.minAmplitude = 15.0f;
  ex.amplitude = 60.0f;
  ex.holdMin = 5;
  ex.holdMax = 25;
  ASSERT_TRUE(host.command(ex));
  host.run(520);
  // The same generator, as the host would build it from the same parameters.
  motorlab::signal::ExcitationSpec<float> spec;
  spec.seed = 777;
  spec.duration = 500 * 0.02f;
  spec.amplitude = 60.0f;
  spec.minAmplitude = 15.0f;
  spec.holdMin = 5;
  spec.holdMax = 25;
  motorlab::signal::Excitation<float> expected;
  ASSERT_TRUE(expected.reset(spec).ok());
  int compared = 0;
  for (const auto& t : host.telemetry) {
    if (t.mode != proto::Mode::kExcitation) continue;
    ASSERT_EQ(t.u, expected.next()) << "sample " << compared;
    ++compared;
  }
  EXPECT_EQ(compared, 500);
  EXPECT_EQ(sim->device().mode(), proto::Mode::kIdle);  // back to idle when done
  EXPECT_NE(host.telemetry.back().statusFlags & proto::flags::kExcitationDone, 0);
  EXPECT_EQ(sim->board().duty(), 0.0f);
}

TEST_F(DeviceTest, EstopIsHonouredInEveryMode) {
  loadController();
  proto::SetMode open;
  open.mode = proto::Mode::kOpenLoop;
  open.duty = 50.0f;
  proto::StartExcitation ex;
  ex.duration = 20.0f;
  ex.minAmplitude = 10.0f;
  ex.amplitude = 50.0f;
  ex.holdMin = 5;
  ex.holdMax = 10;
  for (int which = 0; which < 3; ++which) {
    if (which == 0) {
      ASSERT_TRUE(host.command(open));
    } else if (which == 1) {
      ASSERT_TRUE(host.command(ex));
    } else {
      startStep();
    }
    host.run(10);
    ASSERT_NE(sim->device().mode(), proto::Mode::kIdle);
    EXPECT_TRUE(host.command(proto::Stop{}));
    EXPECT_EQ(sim->device().mode(), proto::Mode::kIdle) << "mode " << which;
    EXPECT_EQ(sim->board().duty(), 0.0f);
    EXPECT_EQ(host.faults.back().code, proto::FaultCode::kEstop);
    host.run(50);
    EXPECT_LT(std::abs(sim->board().plant().speed()), 1e-9) << "the wheel has stopped";
    EXPECT_TRUE(host.command(proto::ClearFault{}));  // re-armed for the next mode
  }
}

TEST_F(DeviceTest, ClosedLoopStepWithASuppliedModelConverges) {
  loadController();
  startStep(2.0f);
  host.run(400);  // 8 s
  const proto::Telemetry& t = host.telemetry.back();
  EXPECT_EQ(t.mode, proto::Mode::kClosedLoop);
  EXPECT_NEAR(t.estimatedPosition, 2.0f, 0.01f);  // the controller lands on its estimate
  // The encoder judges the sensorless estimate: Coulomb friction and the dead band, which the
  // linear model does not know, cost some accuracy but not the landing.
  EXPECT_NEAR(t.measuredPosition, 2.0f, 0.15f);  // measured here: 1.91 m
  EXPECT_NEAR(sim->board().plant().position(), t.measuredPosition, 0.001);
  float peak = 0;
  for (const auto& s : host.telemetry) peak = std::max(peak, std::abs(s.u));
  EXPECT_LE(peak, 100.0f);
}

TEST_F(DeviceTest, InvalidConfigurationIsNackedAndTheOldOneKeepsRunning) {
  loadController();
  startStep();
  host.run(50);
  const double kyBefore = sim->device().controller().Ky()(0, 0);
  proto::SetMpc bad;
  bad.np = 10;
  bad.nc = 8;  // Nc within the wire's 10, beyond the device's maximum of 6
  EXPECT_FALSE(host.command(bad));
  EXPECT_EQ(host.nacks.back().code, proto::Error::kExceedsCapacity);
  EXPECT_EQ(host.nacks.back().detail, static_cast<std::uint8_t>(proto::Field::kNc));
  proto::SetMpc zeroR;
  zeroR.rWeight = 0.0f;  // the MPC needs R > 0: the host's encoder refuses it, so does the device
  EXPECT_FALSE(host.commandUnchecked(zeroR));
  EXPECT_EQ(host.nacks.back().code, proto::Error::kOutOfRange);
  EXPECT_EQ(host.nacks.back().detail, static_cast<std::uint8_t>(proto::Field::kRWeight));
  EXPECT_EQ(sim->device().controller().Ky()(0, 0), kyBefore);
  EXPECT_EQ(sim->device().mode(), proto::Mode::kClosedLoop);
  host.run(350);
  EXPECT_NEAR(host.telemetry.back().estimatedPosition, 2.0f, 0.01f);
}

// SET_ESTIMATOR(friction): its fields checked by protocol::check (the field named in the NACK,
// the running choice kept), then the rig's own friction in front of its linear physics lands a
// 0.2 m step within issue 14's 0.02 m (the friction that holds the wheel short of it is known).
TEST_F(DeviceTest, FrictionEstimatorIsChosenBySetEstimatorAndItsFieldsChecked) {
  loadController();
  proto::SetEstimator friction;
  friction.kind = proto::EstimatorKind::kFriction;
  // DESIGN.md's rig: dead band 2 %; Coulomb torque 0.5 N·m = Kt·i at i = 0.5 / 0.504 A, held at
  // rest by V = R·i = 0.595 V of the 24 V supply: 2.48 % of duty either way.
  friction.deadBand = 2.0f;
  friction.frictionPositive = 100.0f * 0.6f * (0.5f / 0.504f) / 24.0f;
  friction.frictionNegative = 3.0f;  // above the forward level
  EXPECT_FALSE(host.commandUnchecked(friction));
  EXPECT_EQ(host.nacks.back().code, proto::Error::kOutOfRange);
  EXPECT_EQ(host.nacks.back().detail, static_cast<std::uint8_t>(proto::Field::kFrictionNegative));
  friction.frictionNegative = -friction.frictionPositive;
  friction.deadBand = std::nanf("");
  EXPECT_FALSE(host.commandUnchecked(friction));
  EXPECT_EQ(host.nacks.back().code, proto::Error::kNotFinite);
  EXPECT_EQ(host.nacks.back().detail, static_cast<std::uint8_t>(proto::Field::kDeadBand));
  friction.deadBand = 2.0f;
  ASSERT_TRUE(host.command(friction));
  startStep(0.2f);
  host.run(750);  // 15 s, the replication's step
  const proto::Telemetry& t = host.telemetry.back();
  EXPECT_EQ(t.mode, proto::Mode::kClosedLoop);
  EXPECT_NEAR(t.measuredPosition, 0.2f, 0.02f);
  EXPECT_NEAR(t.estimatedPosition, t.measuredPosition, 0.02f);
  // Not while driving: the estimator changes only between runs.
  EXPECT_FALSE(host.command(proto::SetEstimator{}));
  EXPECT_EQ(host.nacks.back().code, proto::Error::kWrongMode);
}

// A new model is checked against the estimator in force, which may not run on it though the
// estimator sent after would: on a bench rig the friction estimator in force refused a model
// with two poles at z = 1 (SET_MODEL: rejected (singular)) that current then took. Hosts send
// SET_ESTIMATOR(sensorless) before every new model (CommandSequence::addModel), which a fresh
// device takes too (protocol 7); any other kind still needs a model first.
TEST_F(DeviceTest, TheSensorlessEstimatorBeforeANewModelLetsTheDeviceTakeIt) {
  proto::SetEstimator kalman;
  kalman.kind = proto::EstimatorKind::kKalman;
  EXPECT_FALSE(host.commandUnchecked(kalman));  // fresh: no model yet
  EXPECT_EQ(host.nacks.back().code, proto::Error::kWrongMode);
  ASSERT_TRUE(host.command(proto::SetEstimator{}));  // sensorless: taken before any model
  loadController();
  proto::SetEstimator friction;
  friction.kind = proto::EstimatorKind::kFriction;
  friction.frictionPositive = 2.5f;
  friction.frictionNegative = -2.5f;
  ASSERT_TRUE(host.command(friction));
  // A model without the position integrator: the friction estimator has no rest state on it.
  motorlab::model::StateSpaceXd drifting = motorlab::test::rigLinearModel();
  drifting.A *= 0.99;
  EXPECT_FALSE(host.commandUnchecked(motorlab::test::toSetModel(drifting)));
  EXPECT_EQ(host.nacks.back().code, proto::Error::kRejected);
  ASSERT_TRUE(host.command(proto::SetEstimator{}));
  EXPECT_TRUE(host.command(motorlab::test::toSetModel(drifting)));
}

// SET_ESTIMATOR(current): its fields checked by protocol::check (the field named in the NACK, the
// running choice kept), a setup the model cannot take refused with the choice before still in
// force; then a closed-loop run calibrates at rest (flagged, the bridge off for the sensor's
// offset, then a small duty for R), and on a rig whose winding runs 20 % hot and whose current
// sensor is 50 mA off, the calibration finds both and a 0.2 m step lands within issue 14's
// mismatch bound, 0.03 m.
TEST_F(DeviceTest, CurrentEstimatorIsChosenBySetEstimatorAndItsFieldsChecked) {
  motorlab::plant::PlantParams<double> hot;  // DESIGN.md's rig, R 0.6 -> 0.72 ohm, +50 mA
  hot.R *= 1.2;
  hot.currentSenseOffset += 0.05 * hot.currentSenseGain;
  ASSERT_TRUE(sim->configurePlant(hot).ok());
  ASSERT_TRUE(host.command(proto::SetRig{}));  // the sensor's datasheet zero: 50 mA off
  loadController();
  proto::SetEstimator friction;
  friction.kind = proto::EstimatorKind::kFriction;
  friction.deadBand = 2.0f;
  friction.frictionPositive = 100.0f * 0.6f * (0.5f / 0.504f) / 24.0f;  // 2.48 % (see above)
  friction.frictionNegative = -friction.frictionPositive;
  ASSERT_TRUE(host.command(friction));
  proto::SetEstimator current = friction;
  current.kind = proto::EstimatorKind::kCurrent;  // R, L and Ke not given
  EXPECT_FALSE(host.commandUnchecked(current));
  EXPECT_EQ(host.nacks.back().code, proto::Error::kOutOfRange);
  EXPECT_EQ(host.nacks.back().detail, static_cast<std::uint8_t>(proto::Field::kResistance));
  current.resistance = 0.6f;  // as identified (cold)
  current.inductance = 1.5e-3f;
  current.backEmf = -3.877f;
  EXPECT_FALSE(host.commandUnchecked(current));
  EXPECT_EQ(host.nacks.back().detail, static_cast<std::uint8_t>(proto::Field::kBackEmf));
  EXPECT_EQ(sim->device().estimator().kind(), proto::EstimatorKind::kFriction);
  current.backEmf = 0.504f / 0.13f;  // [V per m/s at the wheel]
  ASSERT_TRUE(host.command(current));
  EXPECT_EQ(sim->device().estimator().kind(), proto::EstimatorKind::kCurrent);
  // A model without the speed output: the current estimator cannot run on it. Refused, and the
  // model and the estimator in force stay.
  motorlab::model::StateSpaceXd positionOnly = motorlab::test::rigLinearModel();
  positionOnly.C.conservativeResize(1, Eigen::NoChange);
  positionOnly.D.conservativeResize(1, Eigen::NoChange);
  EXPECT_FALSE(host.command(motorlab::test::toSetModel(positionOnly)));
  EXPECT_EQ(host.nacks.back().code, proto::Error::kRejected);
  EXPECT_EQ(sim->device().estimator().kind(), proto::EstimatorKind::kCurrent);

  host.telemetry.clear();
  startStep(0.2f);
  // The calibration: 100 periods with the bridge off, 50 at the calibration duty, 1 off.
  EXPECT_FALSE(sim->board().bridgeEnabled());
  host.run(159);
  std::size_t calibrating = 0;
  float calibrationDuty = 0.0f;
  for (const proto::Telemetry& t : host.telemetry) {
    if ((t.statusFlags & proto::flags::kCalibrating) == 0) continue;
    ++calibrating;
    EXPECT_EQ(t.mode, proto::Mode::kClosedLoop);
    EXPECT_EQ(t.reference, 0.0f);
    calibrationDuty = std::max(calibrationDuty, t.u);
  }
  EXPECT_EQ(calibrating, 151u);
  // Halfway between the dead band and the hold band's edge: the wheel stays put.
  EXPECT_NEAR(calibrationDuty, 2.0f + 0.5f * (friction.frictionPositive - 2.0f), 1e-4f);
  const auto& estimator = sim->device().estimator().current();
  EXPECT_NEAR(estimator.currentOffset(), 0.05f, 0.01f) << "A";
  EXPECT_NEAR(estimator.resistance(), 0.72f, 0.05f * 0.72f) << "ohm";
  host.run(750);  // 15 s, the replication's step
  const proto::Telemetry& t = host.telemetry.back();
  EXPECT_EQ(t.mode, proto::Mode::kClosedLoop);
  EXPECT_EQ(t.statusFlags & proto::flags::kCalibrating, 0);
  EXPECT_NEAR(t.measuredPosition, 0.2f, 0.03f);
  EXPECT_NEAR(t.estimatedPosition, t.measuredPosition, 0.03f);
}

// A board without current sensing cannot run `current`: the run stops at its first period.
TEST_F(DeviceTest, CurrentEstimatorWithoutReadingsStopsTheMotor) {
  loadController();
  ASSERT_TRUE(host.command(paperRigCurrentEstimator()));
  sim->board().setSenseAvailable(false);
  startStep(0.2f);
  host.run(3);
  ASSERT_FALSE(host.faults.empty());
  EXPECT_EQ(host.faults.back().code, proto::FaultCode::kEstimateNotFinite);
  EXPECT_EQ(sim->device().mode(), proto::Mode::kIdle);
  EXPECT_FALSE(sim->board().bridgeEnabled());
}

// TELEMETRY carries the bridge's current and supply, read through the board's ADC path and
// turned into A and V with SET_RIG's sensor constants (test_device_rig: other constants). At a
// steady 30 % duty the rig's physics sets both: i = tauC / Kt + b omega / Kt (what holds the speed
// against friction) and the supply 24 V (no droop in the default rig).
TEST_F(DeviceTest, TelemetryCarriesTheBridgesCurrentAndSupply) {
  host.run(5);
  EXPECT_NEAR(host.telemetry.back().current, 0.0f, 0.05f);  // at rest, the bridge off
  proto::SetMode open;
  open.mode = proto::Mode::kOpenLoop;
  open.duty = 30.0f;
  ASSERT_TRUE(host.command(open));
  host.run(250);  // 5 s: the speed has settled (mechanical time constant J R / Ke^2 = 0.12 s)
  const auto& plant = sim->board().plant();
  const double omega = plant.speed() / 0.13;  // [rad/s] from the wheel's m/s
  const double expected = (0.5 + 0.009 * omega) / 0.504;
  const proto::Telemetry& t = host.telemetry.back();
  EXPECT_NEAR(t.current, expected, 0.02 * expected) << "A";
  EXPECT_NEAR(t.current, plant.current(), 0.02 * expected) << "A, against the plant's own";
  EXPECT_NEAR(t.supply, 24.0f, 0.05f) << "V";
}

// An ACS712-like sensor (185 mV/A around 2.5 V) into the 3 V ADC reads up to +2.7 A, and a 40 %
// drive from rest draws 24 V x 0.4 / 0.6 ohm = 16 A: TELEMETRY flags the periods whose
// conversions read the rail (current_clipped), in open loop as in every mode, and clears the
// flag once the current is back in range (the steady 40 % draws 1.1 A).
TEST_F(DeviceTest, TelemetryFlagsThePeriodsWhoseCurrentReadTheAdcsRail) {
  motorlab::plant::PlantParams<double> acs712;
  acs712.currentSenseGain = 0.185;
  acs712.currentSenseOffset = 2.5;
  ASSERT_TRUE(sim->configurePlant(acs712).ok());  // the device reads with the plant's constants
  host.run(5);
  ASSERT_FALSE(host.telemetry.empty());
  EXPECT_EQ(host.telemetry.back().statusFlags & proto::flags::kCurrentClipped, 0) << "at rest";
  host.telemetry.clear();
  proto::SetMode open;
  open.mode = proto::Mode::kOpenLoop;
  open.duty = 40.0f;
  ASSERT_TRUE(host.command(open));
  host.run(250);
  int clipped = 0;
  for (const proto::Telemetry& t : host.telemetry) {
    if ((t.statusFlags & proto::flags::kCurrentClipped) == 0) continue;
    ++clipped;
    EXPECT_GE(t.current, 2.0f) << "a clipped reading is near the top rail, (3 - 2.5) / 0.185 A";
  }
  EXPECT_GE(clipped, 3);
  EXPECT_LT(clipped, 50);
  const proto::Telemetry& last = host.telemetry.back();
  EXPECT_EQ(last.statusFlags & proto::flags::kCurrentClipped, 0);
  EXPECT_LT(last.current, 2.0f);
}

// A sensor whose zero sits on the ADC's rail (3 V into the 3 V ADC): the calibration at rest of
// a `current` run cannot measure its offset, and the run stops there (the estimate's fault, the
// step's TELEMETRY flagged calibrating and current_clipped, from which the host names the cause).
TEST_F(DeviceTest, CurrentEstimatorsCalibrationRefusesAClippedSensorAtRest) {
  motorlab::plant::PlantParams<double> railed;
  railed.currentSenseOffset = 3.0;
  ASSERT_TRUE(sim->configurePlant(railed).ok());
  loadController();
  ASSERT_TRUE(host.command(paperRigCurrentEstimator()));
  host.telemetry.clear();
  startStep(0.2f);
  host.run(5);
  ASSERT_FALSE(host.faults.empty());
  EXPECT_EQ(host.faults.back().code, proto::FaultCode::kEstimateNotFinite);
  EXPECT_EQ(sim->device().mode(), proto::Mode::kIdle);
  EXPECT_FALSE(sim->board().bridgeEnabled());
  const std::uint16_t both = proto::flags::kCalibrating | proto::flags::kCurrentClipped;
  EXPECT_TRUE(
      std::any_of(host.telemetry.begin(), host.telemetry.end(),
                  [&](const proto::Telemetry& t) { return (t.statusFlags & both) == both; }));
}

TEST_F(DeviceTest, RetuneWhileRunningIsBumpless) {
  loadController(0.1f);
  startStep();
  host.run(30);  // mid-manoeuvre, duty moving
  proto::SetMpc aggressive;
  aggressive.rWeight = 0.01f;
  aggressive.duMin = -20.0f;
  aggressive.duMax = 20.0f;
  const std::size_t before = host.telemetry.size();
  ASSERT_TRUE(host.command(aggressive));
  host.run(5);
  ASSERT_GT(host.telemetry.size(), before + 2);
  float worst = 0;
  for (std::size_t i = before - 1; i + 1 < host.telemetry.size(); ++i) {
    worst = std::max(worst, std::abs(host.telemetry[i + 1].u - host.telemetry[i].u));
  }
  EXPECT_LE(worst, 20.0f + 1e-3f);  // never more than the du limit across the switch
  EXPECT_NEAR(sim->device().controller().config().inputWeight, 0.01f, 1e-9f);
}

// The device reports the gains it built, and they are the host's double-precision design of
// the same model and settings (float against double: within 0.5 %).
TEST_F(DeviceTest, ControllerInfoFollowsEachAcceptedSetMpcWithTheDesignedGains) {
  loadController(0.1f);
  ASSERT_EQ(host.controllerInfos.size(), 1u);  // SET_MODEL before any SET_MPC sends none
  const proto::ControllerInfo info = host.controllerInfos[0];  // a copy: the vector grows
  const auto d = motorlab::test::rigLinearModel();
  EXPECT_EQ(info.nx, d.nx());
  EXPECT_EQ(info.ny, 2);
  EXPECT_EQ(info.np, 30);
  EXPECT_EQ(info.nc, 4);
  EXPECT_EQ(info.constraints, 16);  // u and du, both sides, over Nc = 4 moves

  using Host = motorlab::mpc::Mpc<double, 8, 1, 2, 60, 10, 8>;
  auto design = std::make_unique<Host>();
  Host::Model m;
  m.A = d.A;
  m.B = d.B;
  m.C = d.C;
  m.D = d.D;
  m.ts = d.ts;
  Host::Config c;
  c.outputWeight.resize(2);
  c.outputWeight << 1.0, 0.0;
  c.inputWeight = 0.1;
  c.uMin.setConstant(1, -100);
  c.uMax.setConstant(1, 100);
  c.duMin.setConstant(1, -20);
  c.duMax.setConstant(1, 20);
  ASSERT_TRUE(design->setup(m, c).ok());
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(info.ky[static_cast<std::size_t>(i)], design->Ky()(0, i),
                5e-3 * std::abs(design->Ky()(0, 0)) + 1e-9);
  }
  const double scale = design->Kmpc().cwiseAbs().maxCoeff();
  for (int i = 0; i < info.nx + info.ny; ++i) {
    EXPECT_NEAR(info.kmpc[static_cast<std::size_t>(i)], design->Kmpc()(0, i), 5e-3 * scale) << i;
  }

  proto::SetMpc refused;
  refused.nc = 8;  // > the device's Nc maximum of 6: NACKed, and no CONTROLLER_INFO
  EXPECT_FALSE(host.command(refused));
  EXPECT_EQ(host.controllerInfos.size(), 1u);
  proto::SetMpc lighter;
  lighter.rWeight = 1.0f;
  ASSERT_TRUE(host.command(lighter));
  ASSERT_EQ(host.controllerInfos.size(), 2u);
  EXPECT_LT(std::abs(host.controllerInfos[1].ky[0]), std::abs(info.ky[0]));  // heavier R, gentler
}

TEST_F(DeviceTest, UnknownAndMalformedFramesAreNackedAndNothingMoves) {
  const std::uint8_t junkPayload[3] = {1, 2, 3};
  std::uint8_t frame[proto::kMaxEncodedFrameSize];
  const std::size_t n = proto::encodeFrame(0x7E, 9, junkPayload, 3, frame, sizeof frame);
  sim->board().hostWrite(frame, n);
  // A SET_MODE with a mode byte out of range.
  const std::uint8_t badMode[5] = {9, 0, 0, 0, 0};
  const std::size_t m = proto::encodeFrame(static_cast<std::uint8_t>(proto::MessageType::kSetMode), 10, badMode, 5, frame, sizeof frame);
  sim->board().hostWrite(frame, m);
  host.run(2);
  ASSERT_EQ(host.nacks.size(), 2u);
  EXPECT_EQ(host.nacks[0].code, proto::Error::kUnknownType);
  EXPECT_EQ(host.nacks[1].code, proto::Error::kOutOfRange);
  EXPECT_EQ(sim->device().mode(), proto::Mode::kIdle);
  EXPECT_EQ(sim->board().duty(), 0.0f);
}

// The rig on the device (SET_RIG): the wheel radius and encoder counts per revolution that turn
// counts into metres, and the bridge's sensor constants that turn pin volts into amperes and
// volts. Taken only at rest, range-checked with the field named, reported in HELLO_ACK, and what
// every measured position, speed, current and supply follow. The simulated device measures its
// plant in the plant's own geometry and with its sensors' constants, so a preset with another
// wheel or sensor is right in metres and amperes.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "app/sim/host_board_client.hpp"
#include "rig_model.hpp"

namespace fw = motorlab::firmware;
namespace proto = motorlab::protocol;
using DeviceClient = motorlab::app::HostBoardClient;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct RigTest : ::testing::Test {
  std::unique_ptr<fw::SimulatedDevice> sim = std::make_unique<fw::SimulatedDevice>();
  DeviceClient host{*sim};
  void TearDown() override { EXPECT_EQ(host.protocolErrors, 0); }

  proto::HelloAck hello() {
    host.send(proto::GetInfo{});
    host.run(1);
    EXPECT_FALSE(host.hellos.empty());
    return host.hellos.empty() ? proto::HelloAck{} : host.hellos.back();
  }
  // Starts open loop at 30 % from rest and runs it for `periods`; returns the plant's position
  // at the start [m] (its truth).
  double openLoopRun(int periods) {
    const double start = sim->board().plant().position();
    proto::SetMode open;
    open.mode = proto::Mode::kOpenLoop;
    open.duty = 30.0f;
    EXPECT_TRUE(host.command(open));
    host.run(periods);
    return start;
  }
  void stopAndRest() {
    EXPECT_TRUE(host.command(proto::SetMode{}));
    host.run(100);  // 2 s: the wheel coasts to rest
  }
  void expectNack(const proto::SetRig& rig, proto::Error code, proto::Field field) {
    EXPECT_FALSE(host.commandUnchecked(rig))
        << rig.wheelRadius << " m, " << rig.countsPerRev << ", " << rig.currentGain << " V/A, "
        << rig.currentOffset << " V, " << rig.supplyRatio;
    EXPECT_EQ(host.lastNack().code, code);
    EXPECT_EQ(host.lastNack().detail, static_cast<std::uint8_t>(field));
    EXPECT_EQ(host.lastNack().type, static_cast<std::uint8_t>(proto::MessageType::kSetRig));
  }
};

}  // namespace

TEST_F(RigTest, SetRigIsTakenAtRestRefusedWhileDrivingAndReportedInHelloAck) {
  // After reset: the paper's 0.13 m wheel on the board's encoder (the default plant's 2000).
  proto::HelloAck h = hello();
  EXPECT_FLOAT_EQ(h.wheelRadius, 0.13f);
  EXPECT_EQ(h.countsPerRev, 2000u);

  ASSERT_TRUE(host.command(proto::SetRig{0.05f, 4096}));
  h = hello();
  EXPECT_FLOAT_EQ(h.wheelRadius, 0.05f);
  EXPECT_EQ(h.countsPerRev, 4096u);

  openLoopRun(10);
  EXPECT_FALSE(host.command(proto::SetRig{0.2f, 1000}));  // a run's metres do not change
  EXPECT_EQ(host.lastNack().code, proto::Error::kWrongMode);
  EXPECT_EQ(sim->device().mode(), proto::Mode::kOpenLoop);  // refusing it stops nothing
  h = hello();
  EXPECT_FLOAT_EQ(h.wheelRadius, 0.05f);  // the last good geometry stays
  EXPECT_EQ(h.countsPerRev, 4096u);

  stopAndRest();
  EXPECT_TRUE(host.command(proto::SetRig{0.2f, 1000}));  // idle again: taken
  EXPECT_EQ(sim->device().rig(), (proto::SetRig{0.2f, 1000}));
}

TEST_F(RigTest, SetRigOutsideItsRangesIsNackedNamingTheFieldAndChangesNothing) {
  ASSERT_TRUE(host.command(proto::SetRig{0.05f, 4096}));
  expectNack({0.005f, 2000}, proto::Error::kOutOfRange, proto::Field::kWheelRadius);  // exclusive
  expectNack({0.0f, 2000}, proto::Error::kOutOfRange, proto::Field::kWheelRadius);
  expectNack({-0.13f, 2000}, proto::Error::kOutOfRange, proto::Field::kWheelRadius);
  expectNack({2.01f, 2000}, proto::Error::kOutOfRange, proto::Field::kWheelRadius);
  expectNack({std::nanf(""), 2000}, proto::Error::kNotFinite, proto::Field::kWheelRadius);
  expectNack({INFINITY, 2000}, proto::Error::kNotFinite, proto::Field::kWheelRadius);
  expectNack({0.13f, 0}, proto::Error::kOutOfRange, proto::Field::kCountsPerRev);
  expectNack({0.13f, proto::kMaxCountsPerRev + 1}, proto::Error::kOutOfRange,
             proto::Field::kCountsPerRev);
  // A payload of the wrong length is refused before anything is read from it.
  const std::uint8_t shortPayload[4] = {0, 0, 0, 0x3F};
  const std::uint8_t seq = host.sendRaw(proto::MessageType::kSetRig, shortPayload, 4);
  host.run(1);
  EXPECT_EQ(host.lastNack().seq, seq);
  EXPECT_EQ(host.lastNack().code, proto::Error::kBadLength);
  EXPECT_EQ(sim->device().rig(), (proto::SetRig{0.05f, 4096}));
  // The ends of the ranges are taken.
  EXPECT_TRUE(host.command(proto::SetRig{2.0f, proto::kMaxCountsPerRev}));
  EXPECT_TRUE(host.command(proto::SetRig{0.0051f, 1}));
}

// The same encoder counts read through three geometries: twice the radius is twice the metres,
// twice the counts per revolution half of them. The plant's own travel (0.13 m, 2000 counts) is
// the truth the ratio is taken against.
TEST_F(RigTest, MeasuredPositionAndSpeedFollowTheRigGeometry) {
  struct Case {
    proto::SetRig rig;
    double scale;  // the device's metres per true metre
  };
  for (const Case& c : {Case{{0.26f, 2000}, 2.0}, Case{{0.13f, 4000}, 0.5},
                        Case{{0.13f, 2000}, 1.0}, Case{{0.065f, 500}, 2.0}}) {
    ASSERT_TRUE(host.command(c.rig));
    const double start = openLoopRun(100);  // 2 s at 30 %: some 3 m
    // Speed: counts per period in this geometry (a count's quantisation: 1 in some 80).
    const double speed = sim->board().plant().speed();
    ASSERT_GT(speed, 1.0);
    EXPECT_NEAR(host.telemetry.back().measuredSpeed, c.scale * speed, 0.03 * c.scale * speed)
        << c.rig.wheelRadius << " m, " << c.rig.countsPerRev << " counts/rev";
    // Position, at rest: the run's counts in this geometry, to a count of the plant's encoder.
    stopAndRest();
    const double travel = sim->board().plant().position() - start;
    EXPECT_NEAR(host.telemetry.back().measuredPosition, c.scale * travel,
                2.0 * 2.0 * kPi * 0.13 / 2000 * c.scale)
        << c.rig.wheelRadius << " m, " << c.rig.countsPerRev << " counts/rev";
  }
}

// A plant with another wheel and encoder (0.05 m, 4096 counts/rev): the simulated device starts
// in its geometry, so encoder metres are the plant's true metres without the host saying so.
TEST_F(RigTest, TheSimulatedDeviceMeasuresItsPlantInThePlantsGeometry) {
  motorlab::plant::PlantParams<double> small;
  small.wheelRadius = 0.05;
  small.countsPerRev = 4096;
  ASSERT_TRUE(sim->configurePlant(small).ok());
  proto::HelloAck h = hello();
  EXPECT_FLOAT_EQ(h.wheelRadius, 0.05f);
  EXPECT_EQ(h.countsPerRev, 4096u);
  const double start = openLoopRun(100);
  stopAndRest();
  const double travel = sim->board().plant().position() - start;
  ASSERT_GT(travel, 0.5);
  EXPECT_NEAR(host.telemetry.back().measuredPosition, travel, 2.0 * 2.0 * kPi * 0.05 / 4096);

  // A plant whose wheel the device could not be told about is refused, and nothing changes.
  motorlab::plant::PlantParams<double> huge = small;
  huge.wheelRadius = 3.0;
  EXPECT_FALSE(sim->configurePlant(huge).ok());
  EXPECT_EQ(sim->board().plant().params().wheelRadius, 0.05);
  EXPECT_EQ(sim->device().rig(), (proto::SetRig{0.05f, 4096}));
}

// GIVEN the 0.05 m / 4096 counts plant and its linear physics (the rig's, seen through the
// smaller wheel), WHEN a 1 m step runs closed loop with the encoder-corrected (Kalman) estimate,
// THEN it lands on 1 m by the encoder in metres and by the plant's true position alike. With
// the 0.13 m of old the same counts read 2.6 times too far, and the wheel would stop at 0.38 m.
TEST_F(RigTest, AOneMetreStepOnASmallerWheelLandsOnOneMetre) {
  motorlab::plant::PlantParams<double> small;
  small.wheelRadius = 0.05;
  small.countsPerRev = 4096;
  ASSERT_TRUE(sim->configurePlant(small).ok());
  motorlab::model::StateSpaceXd model = motorlab::test::rigLinearModel();
  model.C *= 0.05 / 0.13;  // x = r θ, v = r ω on the smaller wheel
  ASSERT_TRUE(host.command(motorlab::test::toSetModel(model)));
  proto::SetMpc mpc;  // Table 1
  ASSERT_TRUE(host.command(mpc));
  proto::SetEstimator kalman;
  kalman.kind = proto::EstimatorKind::kKalman;
  ASSERT_TRUE(host.command(kalman));
  proto::SetReference step;
  step.amplitude = 1.0f;
  ASSERT_TRUE(host.command(step));
  const double start = sim->board().plant().position();
  proto::SetMode closed;
  closed.mode = proto::Mode::kClosedLoop;
  ASSERT_TRUE(host.command(closed));
  host.run(500);  // 10 s
  const proto::Telemetry& t = host.telemetry.back();
  EXPECT_EQ(t.mode, proto::Mode::kClosedLoop);
  EXPECT_NEAR(t.measuredPosition, 1.0f, 0.02f);
  EXPECT_NEAR(sim->board().plant().position() - start, 1.0, 0.02);
}

// GIVEN a bridge whose current sensor reads 90 mV/A about 1.65 V and whose supply divider is 1:8
// (the default plant otherwise: 24 V, no sensor noise), WHEN the device is told the defaults'
// constants (45 mV/A about 1.5 V, 1:10) and the motor runs at a steady 30 %, THEN TELEMETRY reads
// what those constants make of the pins: (1.65 + 0.09 i - 1.5) / 0.045 = 2 i + 3.33 A and
// 24 * 0.125 / 0.1 = 30 V; told the sensors' own constants it reads the plant's true current and
// 24 V. While driving a new rig is refused and the last good one stays in force.
TEST_F(RigTest, CurrentAndSupplyFollowTheRigsSensorConstants) {
  motorlab::plant::PlantParams<double> sensed;
  sensed.currentSenseGain = 0.09;
  sensed.currentSenseOffset = 1.65;
  sensed.supplySenseRatio = 0.125;
  ASSERT_TRUE(sim->configurePlant(sensed).ok());
  const proto::SetRig own{0.13f, 2000, 0.09f, 1.65f, 0.125f};
  EXPECT_EQ(sim->device().rig(), own);  // the simulated device starts with its plant's sensors
  proto::HelloAck h = hello();
  EXPECT_FLOAT_EQ(h.currentGain, 0.09f);
  EXPECT_FLOAT_EQ(h.currentOffset, 1.65f);
  EXPECT_FLOAT_EQ(h.supplyRatio, 0.125f);

  ASSERT_TRUE(host.command(proto::SetRig{}));  // the defaults' sensors
  openLoopRun(250);                            // 5 s: the speed has settled (J R / Ke^2 = 0.12 s)
  double truth = sim->board().plant().current();
  ASSERT_GT(truth, 0.5);
  // Telemetry's mean over the last period against the plant's current at its end: the steady
  // state's ripple is well under 1 %.
  EXPECT_NEAR(host.telemetry.back().current, 2.0 * truth + 0.15 / 0.045, 0.02 * truth) << "A";
  EXPECT_NEAR(host.telemetry.back().supply, 30.0f, 0.05f) << "V";

  // Driving: refused, and the run keeps reading with the rig it started with.
  EXPECT_FALSE(host.commandUnchecked(own));
  EXPECT_EQ(host.lastNack().code, proto::Error::kWrongMode);
  EXPECT_EQ(sim->device().rig(), proto::SetRig{});
  host.run(5);
  EXPECT_NEAR(host.telemetry.back().supply, 30.0f, 0.05f) << "V";
  stopAndRest();

  ASSERT_TRUE(host.command(own));
  h = hello();
  EXPECT_FLOAT_EQ(h.currentGain, 0.09f);
  openLoopRun(250);
  truth = sim->board().plant().current();
  EXPECT_NEAR(host.telemetry.back().current, truth, 0.01 * truth) << "A";
  EXPECT_NEAR(host.telemetry.back().supply, 24.0f, 0.05f) << "V";
  stopAndRest();
}

TEST_F(RigTest, SensorConstantsOutsideTheirRangesAreNackedNamingTheFieldAndChangeNothing) {
  const proto::SetRig good{0.05f, 4096, 0.09f, 1.65f, 0.125f};
  ASSERT_TRUE(host.command(good));
  proto::SetRig bad = good;
  for (const float gain : {0.0f, -0.09f}) {
    bad.currentGain = gain;
    expectNack(bad, proto::Error::kOutOfRange, proto::Field::kCurrentGain);
  }
  bad.currentGain = std::nanf("");
  expectNack(bad, proto::Error::kNotFinite, proto::Field::kCurrentGain);
  bad = good;
  bad.currentOffset = INFINITY;
  expectNack(bad, proto::Error::kNotFinite, proto::Field::kCurrentOffset);
  bad = good;
  for (const float ratio : {0.0f, -0.125f, 1.25f}) {
    bad.supplyRatio = ratio;
    expectNack(bad, proto::Error::kOutOfRange, proto::Field::kSupplyRatio);
  }
  EXPECT_EQ(sim->device().rig(), good);
  const proto::HelloAck h = hello();
  EXPECT_FLOAT_EQ(h.currentGain, 0.09f);
  EXPECT_FLOAT_EQ(h.supplyRatio, 0.125f);
  // The ranges' ends are taken: a unity divider, any finite offset.
  EXPECT_TRUE(host.command(proto::SetRig{0.13f, 2000, 1e-3f, -0.5f, 1.0f}));
}

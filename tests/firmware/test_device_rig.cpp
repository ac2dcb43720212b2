// The rig's geometry on the device (SET_RIG): the wheel radius and encoder counts per revolution
// that turn counts into metres. Taken only at rest, range-checked with the field named, reported
// in HELLO_ACK, and what every measured position and speed follow. The simulated device measures
// its plant in the plant's own geometry, so a preset with another wheel is right in metres.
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
    EXPECT_FALSE(host.commandUnchecked(rig)) << rig.wheelRadius << " m, " << rig.countsPerRev;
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

// Friction-aware identification and the armature's constants, on data from the nonlinear rig
// (core/plant, whose friction and circuit constants are known in closed form), and on EMPS.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <vector>

#include "core/ident/friction.hpp"
#include "core/ident/motor.hpp"
#include "core/ident/identify.hpp"
#include "core/ident/preprocess.hpp"
#include "core/ident/validate.hpp"
#include "core/plant/plant.hpp"
#include "core/signal/excitation.hpp"
#include "ident_test_util.hpp"

namespace motorlab::ident {
namespace {

constexpr double kTs = 0.02;

// A record of the default rig as the device takes it: u(k) over period k, position and speed
// read at the start of k; current and supply: the means over period k - 1 at the ADC's
// conversion instants (the plant's truth, without the sensor's quantisation).
struct Record {
  Dataset data;
  Eigen::VectorXd current, supply;
};

Record record(const std::vector<signal::ExcitationSpec<double>>& segments) {
  plant::Plant<double> rig;
  std::vector<double> u, pos, speed, cur, sup;
  for (const auto& spec : segments) {
    signal::Excitation<double> ex;
    EXPECT_TRUE(ex.reset(spec).ok());
    while (!ex.finished()) {
      pos.push_back(rig.measuredPosition());
      speed.push_back(rig.measuredSpeed());
      cur.push_back(rig.sampledCurrent());
      sup.push_back(rig.sampledSupply());
      u.push_back(ex.next());
      rig.step(u.back(), kTs);
    }
  }
  Record r;
  const auto n = static_cast<Eigen::Index>(u.size());
  r.data.ts = kTs;
  r.data.time = Eigen::VectorXd::LinSpaced(n, 0.0, kTs * static_cast<double>(n - 1));
  r.data.u = Eigen::Map<Eigen::RowVectorXd>(u.data(), n);
  r.data.y.resize(2, n);
  r.data.y.row(0) = Eigen::Map<Eigen::RowVectorXd>(pos.data(), n);
  r.data.y.row(1) = Eigen::Map<Eigen::RowVectorXd>(speed.data(), n);
  r.data.inputs = {{"duty", "%"}};
  r.data.outputs = {{"position", "m"}, {"speed", "m/s"}};
  r.current = Eigen::Map<Eigen::VectorXd>(cur.data(), n);
  r.supply = Eigen::Map<Eigen::VectorXd>(sup.data(), n);
  return r;
}

signal::ExcitationSpec<double> staircase(double amplitude, int steps, int hold) {
  signal::ExcitationSpec<double> s;
  s.kind = signal::ExcitationKind::kSteps;
  s.amplitude = amplitude;
  s.steps = steps;
  s.holdMin = hold;
  s.duration = 4.0 * steps * hold * kTs;  // 0 -> +A -> -A -> 0
  return s;
}

signal::ExcitationSpec<double> randomPwm() {
  signal::ExcitationSpec<double> s;  // the replication's: 40..60 %, held 5..25 samples
  s.minAmplitude = 40;
  s.amplitude = 60;
  s.duration = 30;
  return s;
}

// The rig's level in duty: 100 R tauC / (Kt Vsupply).
constexpr double kLevel = 100.0 * 0.6 * 0.5 / (0.504 * 24.0);

}  // namespace

TEST(FrictionFit, TheSteadyStateMapFindsTheRigsCoulombLevels) {
  // GIVEN random PWM, then the slow staircase to +-25 % held 1 s a level (every level settles),
  const Record r = record({randomPwm(), staircase(25, 10, 50)});
  FrictionFitOptions o;
  o.dead_band = 2.0;
  o.identify.order = 4;
  o.identify.horizons = {15};
  o.identify.weightings = {Weighting::kMoesp};
  o.identify.pem.max_iterations = 3;
  // WHEN the friction-aware fit runs on it,
  auto fit = identifyWithFriction(r.data, o);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  // THEN the levels are the physics' to 0.5 %, from the staircase's settled holds (34 move:
  // 5 .. 25 % each way, twice but at the turns; the random PWM's holds are too short).
  EXPECT_TRUE(fit->steady_state);
  EXPECT_EQ(fit->steady_points, 34);
  EXPECT_NEAR(fit->friction.levelPositive, kLevel, 0.005 * kLevel);
  EXPECT_NEAR(fit->friction.levelNegative, -kLevel, 0.005 * kLevel);
  // and the model with its stick logic replays the record.
  EXPECT_GT(fit->fit[0], 99.0);
}

TEST(FrictionFit, AtOrder4WithoutSettledHoldsFindsTheRigsCoulombLevels) {
  // GIVEN low random PWM (5..15 %, held 5..25 samples: the wheel sticks and breaks away often;
  // no hold long enough to settle),
  signal::ExcitationSpec<double> low = randomPwm();
  low.minAmplitude = 5;
  low.amplitude = 15;
  low.duration = test::kOptimised ? 30 : 15;  // ASan builds: half (both pass the same bounds)
  const Record r = record({low});
  FrictionFitOptions o;
  o.dead_band = 2.0;
  o.identify.order = 4;
  o.iterations = 3;
  // WHEN the friction-aware fit runs at the CLI's order (the cascade from order 2, step 5),
  auto fit = identifyWithFriction(r.data, o);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  for (const std::string& note : fit->notes) std::printf("%s\n", note.c_str());
  // THEN the levels are the physics' to a tenth (0.25 % of duty, the CLI test's bound; before
  // the cascade: +1.44 / -1.54), and the model replays the record with its stick logic.
  EXPECT_FALSE(fit->steady_state);
  EXPECT_NEAR(fit->friction.levelPositive, kLevel, 0.1 * kLevel);
  EXPECT_NEAR(fit->friction.levelNegative, -kLevel, 0.1 * kLevel);
  auto replay = simulateWithFriction(fit->discrete, fit->friction, r.data.u, r.data.y);
  ASSERT_TRUE(replay.ok());
  EXPECT_GT(replay->fit[0], 95.0);
  EXPECT_GT(replay->fit[1], 95.0);
}

TEST(FrictionFit, TheEffectiveInputIsTheDriveLessTheLevelOfTheMotionsDirection) {
  Dataset d;
  d.ts = kTs;
  d.u = (Eigen::RowVectorXd(5) << 10, 10, -10, 1.5, 1.5).finished();
  // Speeds read at the start of each sample: the next one is the period's.
  d.y = (Eigen::MatrixXd(2, 5) << 0, 0, 0, 0, 0, 0, 1, 1, -1, 0).finished();
  d.time = Eigen::VectorXd::LinSpaced(5, 0, 0.08);
  FrictionModel f;
  f.deadBand = 2;
  f.levelPositive = 2.5;
  f.levelNegative = -3.0;
  FrictionFitOptions o;
  o.rest_speed = 0.1;
  Eigen::VectorXd sign;
  const Eigen::VectorXd ueff = effectiveInput(d, f, o, &sign);
  EXPECT_EQ(sign, (Eigen::VectorXd(5) << 1, 1, -1, 0, 0).finished());
  EXPECT_EQ(ueff, (Eigen::VectorXd(5) << 7.5, 7.5, -7.0, 0, 0).finished());
}

TEST(MotorFit, RecoversTheArmaturesConstantsAndTheDeadBand) {
  // GIVEN random PWM and a fine staircase to +-6 % in 0.1 % steps (the dead band's test),
  const Record r = record({randomPwm(), staircase(6, 60, 4)});
  MotorFitOptions o;
  o.estimate_dead_band = true;
  // WHEN R, Ke, L and the dead band are fitted,
  auto fit =
      fitMotor(r.data.u.row(0).transpose(), r.supply, r.current, r.data.y.row(1).transpose(), o);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  // THEN R = 0.6 ohm, Ke = 0.504 / 0.13 V per m/s, L = the mean's effective 1.5 mH - R T / 40,
  // and the dead band 2 % to the staircase's step.
  EXPECT_NEAR(fit->resistance, 0.6, 0.005 * 0.6);
  EXPECT_NEAR(fit->back_emf, 0.504 / 0.13, 0.002 * 0.504 / 0.13);
  EXPECT_NEAR(fit->inductance, 1.5e-3 - 0.6 * kTs / 40.0, 0.3e-3);
  EXPECT_TRUE(fit->dead_band_estimated);
  EXPECT_NEAR(fit->dead_band, 2.0, 0.1);
}

TEST(MotorFit, ReadsRunsRecordedApartEachOnItsOwn) {
  // GIVEN random PWM and the fine staircase recorded as two runs, each from rest, joined (the
  // replication's experiments: the first ends driven, the second starts with nothing flowing),
  const Record a = record({randomPwm()});
  const Record b = record({staircase(6, 60, 4)});
  const Eigen::Index na = a.data.u.cols(), nb = b.data.u.cols();
  const auto join = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
    Eigen::VectorXd j(na + nb);
    j << x, y;
    return j;
  };
  ASSERT_NE(a.data.u(0, na - 1), 0.0);  // the first run ends driven
  MotorFitOptions o;
  o.estimate_dead_band = true;
  o.run_starts = {na};
  // WHEN the fit is told where the second run starts,
  auto fit = fitMotor(join(a.data.u.row(0).transpose(), b.data.u.row(0).transpose()),
                      join(a.supply, b.supply), join(a.current, b.current),
                      join(a.data.y.row(1).transpose(), b.data.y.row(1).transpose()), o);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  // THEN it reads the armature as from one continuous record (the physics' R and Ke).
  EXPECT_NEAR(fit->resistance, 0.6, 0.005 * 0.6);
  EXPECT_NEAR(fit->back_emf, 0.504 / 0.13, 0.002 * 0.504 / 0.13);
  EXPECT_NEAR(fit->dead_band, 2.0, 0.1);
}

TEST(MotorFit, NamesWhatIsWrong) {
  const Eigen::VectorXd four = Eigen::VectorXd::Ones(4);
  EXPECT_NE(
      fitMotor(four, four, four, Eigen::VectorXd::Ones(3)).error().message.find("same length"),
      std::string::npos);
  MotorFitOptions o;
  o.ts = 0;
  EXPECT_NE(fitMotor(four, four, four, four, o).error().message.find("ts"), std::string::npos);
  EXPECT_NE(fitMotor(four, four, four, four).error().message.find("too few"), std::string::npos);
}

// EMPS (tests/data/emps): the friction-aware fit on real data, 50 Hz, order 2 (the axis'
// physics: an integrator and one mechanical pole). The data hold no settled levels (closed loop),
// so the levels come from the least-squares iterations.
namespace {

Dataset loadEmps(const char* file) {
  CsvOptions o;
  o.time_column = "time_s";
  o.input_columns = {"force_in_N"};
  o.output_columns = {"position_m"};
  Expected<Dataset> d = readCsv(std::string(MOTORLAB_EMPS_DIR) + "/" + file, o);
  EXPECT_TRUE(d.ok()) << d.error().message;
  Expected<Dataset> q = decimateDataset(d.value(), 20);
  EXPECT_TRUE(q.ok());
  return q.value();
}

struct EmpsFits {
  double linear = 0, friction = 0;
  FrictionModel levels;
};

EmpsFits fitEmps(int order) {
  Dataset est = loadEmps("emps_estimation.csv");
  const Dataset val = loadEmps("emps_validation.csv");
  EmpsFits out;
  // Ours today (test_emps.cpp, BENCHMARKS.md): the mean force removed, the integrator pinned.
  Dataset centred = est;
  const double mu = est.u.mean();
  centred.u.array() -= mu;
  IdentifyOptions io;
  io.order = order;
  io.pem.integrators = 1;
  auto linear = identify(centred, io);
  EXPECT_TRUE(linear.ok());
  auto cl = compare(linear->discrete(), (val.u.array() - mu).matrix(), val.y);
  EXPECT_TRUE(cl.ok());
  out.linear = cl->fit[0];
  FrictionFitOptions fo;
  fo.identify = io;
  fo.iterations = 3;
  auto fit = identifyWithFriction(est, fo);
  EXPECT_TRUE(fit.ok()) << fit.error().message;
  out.levels = fit->friction;
  auto cf = simulateWithFriction(fit->discrete, fit->friction, val.u, val.y);
  EXPECT_TRUE(cf.ok());
  out.friction = cf->fit[0];
  return out;
}

// The tests judge the same fits, made once per order (seconds under ASan).
const EmpsFits& empsValidation(int order = 2) {
  static std::map<int, EmpsFits> fits;
  if (fits.count(order) == 0) fits[order] = fitEmps(order);
  return fits[order];
}

}  // namespace

TEST(FrictionFitEmps, FindsAsymmetricCoulombFrictionAroundTheForceOffset) {
  const EmpsFits& f = empsValidation();
  std::printf("EMPS 50 Hz order 2: linear %.2f %%, friction-aware %.2f %% (levels %+.3f / %+.3f)\n",
              f.linear, f.friction, f.levels.levelPositive, f.levels.levelNegative);
  // The axis' friction: a Coulomb level each way around a negative offset (the benchmark's
  // reference model: Fc 20.4 N, offset -3.2 N, i.e. +0.49 / -0.67 of the input's unit).
  EXPECT_GT(f.levels.levelPositive, 0.2);
  EXPECT_LT(f.levels.levelNegative, -0.3);
  EXPECT_LT(f.levels.levelPositive + f.levels.levelNegative, 0.0);
  EXPECT_GT(f.friction, 85.0);
}

// Issue 14, Must show 6: against our linear fit of the same order (the axis' physics), the force
// offset removed and the integrator pinned, 94.20 %. The friction-aware fit's levels and linear
// part are refined together on the estimation run (friction.hpp step 4) and it validates with
// its stick logic at 95.41 % (BENCHMARKS.md); without step 4 it was 93.60 %. It does not reach
// the linear fits of order 4 (96.53 % pinned, 96.16 % the CLI's defaults with the input offset).
TEST(FrictionFitEmps, BeatsTheLinearFitOnTheValidationRun) {
  const EmpsFits& f = empsValidation();
  EXPECT_GT(f.friction, f.linear);
}

// Order 4 is the CLI's default (identify, identifyRig). Without a steady-state map the fit runs
// order 2 first (friction.hpp step 5); at order 3 and 4 it was 18.71 / -44.46 % on the validation
// run (a pole at z = 1.002 besides the integrator, grown by the first fit). Then it kept order 2
// (95.41 %) where the linear fit of order 4 validates at 96.52 %: its extra poles, a 0.55 Hz
// resonance, absorb the friction of this periodic run (BENCHMARKS.md, emps_friction_report).
// A higher order must validate no worse than the physics' order 2 it started from, to within
// half a point, nor than the linear fit of its own order, to within 0.05 point (the friction-free
// start, step 5, is one of its candidates).
TEST(FrictionFitEmps, AHigherOrderDoesNotFallBelowThePhysicsOrderNorItsLinearFit) {
  if (!test::kOptimised) GTEST_SKIP() << "optimised builds only (four fits per order under ASan)";
  const EmpsFits& physics = empsValidation(2);
  for (int order : {3, 4}) {
    const EmpsFits& f = empsValidation(order);
    std::printf(
        "EMPS 50 Hz order %d: linear %.2f %%, friction-aware %.2f %% (levels %+.3f / %+.3f)\n",
        order, f.linear, f.friction, f.levels.levelPositive, f.levels.levelNegative);
    EXPECT_GE(f.friction, physics.friction - 0.5) << "order " << order;
    EXPECT_GE(f.friction, f.linear - 0.05) << "order " << order;
  }
}

TEST(FrictionFit, NamesWhatIsWrong) {
  const Record r = record({randomPwm()});
  FrictionFitOptions o;
  o.joint_iterations = -1;
  auto fit = identifyWithFriction(r.data, o);
  ASSERT_FALSE(fit.ok());
  EXPECT_NE(fit.error().message.find("joint_iterations"), std::string::npos);
  o.joint_iterations = 30;
  o.iterations = 51;
  fit = identifyWithFriction(r.data, o);
  ASSERT_FALSE(fit.ok());
  EXPECT_NE(fit.error().message.find("iterations"), std::string::npos);
  o.iterations = 0;
  o.linear_samples = -1;
  fit = identifyWithFriction(r.data, o);
  ASSERT_FALSE(fit.ok());
  EXPECT_NE(fit.error().message.find("linear_samples"), std::string::npos);
}

}  // namespace motorlab::ident

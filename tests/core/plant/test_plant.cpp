#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/plant/plant.hpp"
#include "core/plant/preset_json.hpp"

namespace pl = motorlab::plant;

namespace {

constexpr double kTs = 0.02;  // [s] control period
constexpr double kPi = 3.14159265358979323846;

// Runs the plant for `seconds` at a fixed duty.
template <typename T>
void run(pl::Plant<T>& plant, double duty, double seconds, double ts = kTs) {
  const int n = static_cast<int>(std::lround(seconds / ts));
  for (int k = 0; k < n; ++k) plant.step(static_cast<T>(duty), static_cast<T>(ts));
}

// Steady state of the DESIGN.md equations (independent of the simulator's integrator):
// Kt (V − Ke ω)/R = b ω + τc + τload  =>  ω = (Kt V / R − τc − τload) / (Kt Ke / R + b).
double steadyOmega(double volts, const pl::PlantParams<double>& p) {
  return (p.Ke * volts / p.R - p.tauC - p.loadTorque) / (p.Ke * p.Ke / p.R + p.b);
}

// With supply droop V = Vs − Rs·i: the fixed point of V (a contraction, factor ~0.02).
double steadyOmegaWithDroop(const pl::PlantParams<double>& p) {
  double v = p.vSupply;
  for (int k = 0; k < 50; ++k) {
    const double w = steadyOmega(v, p);
    v = p.vSupply - p.supplyResistance * ((p.b * w + p.tauC + p.loadTorque) / p.Ke);
  }
  return steadyOmega(v, p);
}

}  // namespace

TEST(Plant, DefaultsAreDesignValues) {
  const pl::PlantParams<double> p;
  EXPECT_EQ(p.R, 0.6);
  EXPECT_EQ(p.L, 1.5e-3);
  EXPECT_EQ(p.Ke, 0.504);
  EXPECT_EQ(p.J, 0.05);
  EXPECT_EQ(p.b, 0.009);
  EXPECT_EQ(p.tauC, 0.5);
  EXPECT_EQ(p.wheelRadius, 0.13);
  EXPECT_EQ(p.vSupply, 24.0);
  EXPECT_EQ(p.deadBand, 2.0);
  EXPECT_EQ(p.countsPerRev, 2000);
  EXPECT_TRUE(pl::validate(p).ok());
}

TEST(Plant, NoLoadSpeedAndCurrentAtFullDuty) {
  pl::Plant<double> plant;
  run(plant, 100.0, 3.0);  // 25 mechanical time constants (~0.12 s)
  // The rig: 434 rpm = 5.9 m/s at the wheel, 1.8 A at 24 V.
  EXPECT_NEAR(plant.speed(), 5.9, 0.03 * 5.9);
  EXPECT_NEAR(plant.omega() * 60.0 / (2.0 * kPi), 434.0, 0.03 * 434.0);
  EXPECT_NEAR(plant.current(), 1.8, 0.05 * 1.8);
  // Against the closed-form steady state of the equations, much tighter.
  EXPECT_NEAR(plant.omega(), steadyOmega(24.0, plant.params()), 1e-6);
  EXPECT_NEAR(plant.current(), (0.009 * plant.omega() + 0.5) / 0.504, 1e-6);
  // Measured speed from count differences: within one count per period.
  EXPECT_NEAR(plant.measuredSpeed(), plant.speed(), plant.metresPerCount() / kTs + 1e-9);
  // Reverse is symmetric.
  pl::Plant<double> back;
  run(back, -100.0, 3.0);
  EXPECT_NEAR(back.speed(), -plant.speed(), 1e-9);
}

TEST(Plant, FloatMatchesDouble) {
  pl::Plant<float> f;
  pl::Plant<double> d;
  for (int k = 0; k < 150; ++k) {  // 3 s of a duty staircase with reversals
    const double duty = (k / 25) % 2 == 0 ? 60.0 - k * 0.2 : -45.0;
    f.step(static_cast<float>(duty), static_cast<float>(kTs));
    d.step(duty, kTs);
    ASSERT_NEAR(f.speed(), d.speed(), 2e-4 * 5.9) << k;
  }
  EXPECT_NEAR(f.position(), d.position(), 1e-4 + 1e-4 * std::fabs(d.position()));
  EXPECT_LE(std::abs(f.encoderCounts() - d.encoderCounts()), 1);
}

TEST(Plant, SubstepIsConverged) {
  // Halving the sub-step ten-fold changes a fast transient by less than 0.1 %.
  pl::PlantParams<double> fine;
  fine.maxSubstep = 1e-5;
  pl::Plant<double> a;
  pl::Plant<double> b;
  ASSERT_TRUE(b.configure(fine).ok());
  run(a, 80.0, 0.1);
  run(b, 80.0, 0.1);
  EXPECT_EQ(a.substeps(), 200);
  EXPECT_EQ(b.substeps(), 2000);
  EXPECT_NEAR(a.speed(), b.speed(), 1e-3 * std::fabs(b.speed()));
  EXPECT_NEAR(a.current(), b.current(), 1e-3 * std::fabs(b.current()));
}

TEST(Plant, ElectricalTimeConstant) {
  // Duty 2.3 %: above the dead band, the stall torque 0.46 N·m is below τc, so the wheel holds
  // and the current is the pure RL response: i(t) = V/R (1 − exp(−t R / L)), L/R = 2.5 ms.
  pl::Plant<double> plant;
  const double iSteady = 24.0 * 0.023 / 0.6;
  plant.step(2.3, 0.0025);
  EXPECT_NEAR(plant.current(), iSteady * (1.0 - std::exp(-1.0)), 1e-9);
  plant.step(2.3, 0.0025);
  EXPECT_NEAR(plant.current(), iSteady * (1.0 - std::exp(-2.0)), 1e-9);
  pl::Plant<float> pf;
  pf.step(2.3f, 0.0025f);
  EXPECT_NEAR(pf.current(), iSteady * (1.0 - std::exp(-1.0)), 1e-5);
}

TEST(Plant, DeadBandGivesNoMotion) {
  pl::Plant<double> plant;
  run(plant, 1.9, 5.0);
  EXPECT_EQ(plant.voltage(), 0.0);
  EXPECT_EQ(plant.current(), 0.0);
  EXPECT_EQ(plant.speed(), 0.0);
  EXPECT_EQ(plant.position(), 0.0);
  EXPECT_EQ(plant.encoderCounts(), 0);
  run(plant, -1.9, 5.0);
  EXPECT_EQ(plant.position(), 0.0);
  // Just outside the dead band the driver applies Vsupply·u/100.
  plant.step(2.0, kTs);
  EXPECT_NEAR(plant.voltage(), 0.48, 1e-12);
}

TEST(Plant, StictionHoldsBelowCoulombTorqueAndBreaksAwayAbove) {
  // Stall torque Kt·V/R = 0.2016 N·m per % of duty; τc = 0.5 N·m breaks away at 2.48 %.
  pl::Plant<double> hold;
  run(hold, 2.3, 10.0);
  EXPECT_TRUE(hold.stuck());
  EXPECT_EQ(hold.speed(), 0.0);
  EXPECT_EQ(hold.position(), 0.0);
  EXPECT_NEAR(hold.current() * 0.504, 0.2016 * 2.3, 1e-9);

  pl::Plant<double> slip;
  run(slip, 2.7, 10.0);
  EXPECT_FALSE(slip.stuck());
  const double omega = steadyOmega(24.0 * 0.027, slip.params());  // 0.1025 rad/s
  EXPECT_NEAR(slip.omega(), omega, 1e-6);
  // 10 s at that speed, less the ~0.12 s start-up lag.
  EXPECT_NEAR(slip.position(), 0.13 * omega * (10.0 - 0.118), 0.02 * 0.13 * omega * 10.0);
}

TEST(Plant, CoastDownStopsAndStaysStopped) {
  pl::Plant<double> plant;
  run(plant, 100.0, 1.0);
  ASSERT_GT(plant.speed(), 5.0);
  run(plant, 0.0, 3.0);  // brake through the shorted armature, then friction holds it
  EXPECT_TRUE(plant.stuck());
  EXPECT_EQ(plant.omega(), 0.0);
  const double x = plant.position();
  const auto counts = plant.encoderCounts();
  run(plant, 0.0, 5.0);
  EXPECT_EQ(plant.position(), x);  // no creep, no chatter around zero
  EXPECT_EQ(plant.encoderCounts(), counts);
  EXPECT_EQ(plant.measuredSpeed(), 0.0);
}

TEST(Plant, LoadTorqueBelowFrictionHoldsAboveItBacksDrives) {
  pl::PlantParams<double> p;
  p.loadTorque = 0.4;
  pl::Plant<double> plant;
  ASSERT_TRUE(plant.configure(p).ok());
  run(plant, 0.0, 5.0);
  EXPECT_EQ(plant.position(), 0.0);
  plant.setLoadTorque(0.6);  // 0.1 N·m above τc, against the shorted armature
  run(plant, 0.0, 5.0);
  EXPECT_NEAR(plant.omega(), -(0.6 - 0.5) / (0.504 * 0.504 / 0.6 + 0.009), 1e-6);
}

TEST(Plant, SupplyDroopSlowsTheMotor) {
  pl::PlantParams<double> p;
  p.supplyResistance = 0.5;  // [Ω]
  pl::Plant<double> plant;
  ASSERT_TRUE(plant.configure(p).ok());
  run(plant, 100.0, 6.0);  // the droop slows the mechanics: τ ≈ J (R + Rs) / Ke² = 0.22 s
  EXPECT_NEAR(plant.omega(), steadyOmegaWithDroop(p), 1e-5);
  EXPECT_LT(plant.speed(), 5.88);
}

TEST(Plant, EncoderCountsAreConsistentWithPosition) {
  pl::Plant<double> plant;
  const double metresPerCount = 2.0 * kPi * 0.13 / 2000.0;  // 0.408 mm
  EXPECT_NEAR(plant.metresPerCount(), metresPerCount, 1e-15);
  for (int k = 0; k < 400; ++k) {
    const double duty = 70.0 * std::sin(0.05 * k);
    plant.step(duty, kTs);
    // The count is the whole number of counts travelled: floor(x / m_per_count).
    ASSERT_EQ(plant.encoderCounts64(),
              static_cast<std::int64_t>(std::floor(plant.position() / metresPerCount + 1e-9)))
        << k;
    ASSERT_NEAR(plant.measuredPosition(), plant.position(), metresPerCount);
  }
  // One full output revolution is 2000 counts: run forward until about 1 rev and check.
  pl::Plant<double> rev;
  while (rev.angle() < 2.0 * kPi) rev.step(30.0, 0.001);
  EXPECT_GE(rev.encoderCounts(), 2000);
  EXPECT_LE(rev.encoderCounts(), 2000 + 30);  // < 1 ms of travel past the mark
}

TEST(Plant, NoiseIsRepeatableWithASeed) {
  pl::PlantParams<double> p;
  p.encoderNoiseCounts = 2.0;
  p.speedNoise = 0.05;
  p.seed = 42;
  pl::Plant<double> a;
  pl::Plant<double> b;
  pl::Plant<double> c;
  ASSERT_TRUE(a.configure(p).ok());
  ASSERT_TRUE(b.configure(p).ok());
  p.seed = 43;
  ASSERT_TRUE(c.configure(p).ok());
  double diffAc = 0.0;
  double sumSq = 0.0;
  constexpr int kN = 2000;
  for (int k = 0; k < kN; ++k) {
    a.step(0.0, kTs);  // at rest: the measured speed is pure noise
    b.step(0.0, kTs);
    c.step(0.0, kTs);
    ASSERT_EQ(a.measuredSpeed(), b.measuredSpeed());
    ASSERT_EQ(a.encoderCounts(), b.encoderCounts());
    diffAc += std::fabs(a.measuredSpeed() - c.measuredSpeed());
    sumSq += a.measuredSpeed() * a.measuredSpeed();
  }
  EXPECT_GT(diffAc, 1.0);
  EXPECT_EQ(a.position(), 0.0);  // noise is in the measurement, not the motion
  // Speed noise: 0.05 m/s plus count noise of 2 counts at each end over 20 ms:
  // sqrt(0.05² + 2·(2·0.408e-3/0.02)²) = 0.0762 m/s.
  const double sd = std::sqrt(sumSq / kN);
  EXPECT_NEAR(sd, 0.0762, 0.1 * 0.0762);
  a.reset();
  b.step(0.0, kTs);
  a.step(0.0, kTs);
  pl::Plant<double> fresh;
  p.seed = 42;
  ASSERT_TRUE(fresh.configure(p).ok());
  fresh.step(0.0, kTs);
  EXPECT_EQ(a.measuredSpeed(), fresh.measuredSpeed());  // reset() restarts the sequence
}

TEST(Plant, ValidationNamesTheParameter) {
  pl::PlantParams<double> p;
  pl::Plant<double> plant;
  p.R = 0.0;
  motorlab::Status s = plant.configure(p);
  EXPECT_EQ(s.code, motorlab::ErrorCode::kInvalidArgument);
  EXPECT_STREQ(s.message, "plant.R: must be positive");
  p = {};
  p.L = -1e-3;
  EXPECT_STREQ(pl::validate(p).message, "plant.L: must be positive");
  p = {};
  p.J = 0.0;
  EXPECT_STREQ(pl::validate(p).message, "plant.J: must be positive");
  p = {};
  p.wheelRadius = 0.0;
  EXPECT_STREQ(pl::validate(p).message, "plant.wheelRadius: must be positive");
  p = {};
  p.b = -0.001;
  EXPECT_STREQ(pl::validate(p).message, "plant.b: must not be negative");
  p = {};
  p.tauC = -0.1;
  EXPECT_STREQ(pl::validate(p).message, "plant.tauC: must not be negative");
  p = {};
  p.deadBand = 50.5;
  EXPECT_STREQ(pl::validate(p).message, "plant.deadBand: must be in [0, 50] %");
  p = {};
  p.deadBand = 50.0;
  EXPECT_TRUE(pl::validate(p).ok());
  p = {};
  p.maxSubstep = 1e-12;  // 2e10 sub-steps a period: refused, not a stalled simulation
  EXPECT_STREQ(pl::validate(p).message, "plant.maxSubstep: must be in [1e-6, 1e-3] s");
  p.maxSubstep = 1e-6;
  EXPECT_TRUE(pl::validate(p).ok());
  p = {};
  p.R = std::nan("");
  EXPECT_EQ(pl::validate(p).code, motorlab::ErrorCode::kNotFinite);
  p = {};
  p.b = 0.0;
  p.tauC = 0.0;
  EXPECT_TRUE(pl::validate(p).ok());
  // A refused configuration leaves the running one in place.
  run(plant, 50.0, 0.2);
  const double x = plant.position();
  p.J = -1.0;
  EXPECT_FALSE(plant.configure(p).ok());
  EXPECT_EQ(plant.position(), x);
  EXPECT_EQ(plant.params().R, 0.6);
}

// ---- JSON presets
// ---------------------------------------------------------------------------------

TEST(PlantPreset, DefaultFileHoldsTheDefaults) {
  auto preset = pl::loadPreset(MOTORLAB_RESOURCES_DIR "/plants/default.json");
  ASSERT_TRUE(preset.ok()) << preset.error().message;
  EXPECT_EQ(preset->name, "default");
  EXPECT_TRUE(preset->warnings.empty()) << preset->warnings.front();
  const pl::PlantParams<double> d;
  const auto& p = preset->params;
  EXPECT_EQ(p.R, d.R);
  EXPECT_EQ(p.L, d.L);
  EXPECT_EQ(p.Ke, d.Ke);
  EXPECT_EQ(p.J, d.J);
  EXPECT_EQ(p.b, d.b);
  EXPECT_EQ(p.tauC, d.tauC);
  EXPECT_EQ(p.wheelRadius, d.wheelRadius);
  EXPECT_EQ(p.vSupply, d.vSupply);
  EXPECT_EQ(p.deadBand, d.deadBand);
  EXPECT_EQ(p.countsPerRev, d.countsPerRev);
  EXPECT_EQ(p.maxSubstep, d.maxSubstep);
}

TEST(PlantPreset, HeavyLoadIsSlower) {
  auto preset = pl::loadPreset(MOTORLAB_RESOURCES_DIR "/plants/heavy_load.json");
  ASSERT_TRUE(preset.ok()) << preset.error().message;
  EXPECT_TRUE(preset->warnings.empty());
  EXPECT_EQ(preset->params.J, 0.08);
  EXPECT_EQ(preset->params.seed, 7u);
  pl::Plant<double> plant;
  ASSERT_TRUE(plant.configure(preset->params).ok());
  run(plant, 100.0, 8.0);
  // Noise-free truth against the closed form with friction, load and droop.
  EXPECT_NEAR(plant.omega(), steadyOmegaWithDroop(preset->params), 1e-4);
  EXPECT_LT(plant.speed(), 5.7);
}

TEST(PlantPreset, MissingFieldsKeepDefaultsAndAreListed) {
  // A version 0 preset (no "format"): every key optional, unknown keys ignored, both listed.
  auto preset = pl::presetFromJson(R"({"name": "x", "plant": {"R": 0.7, "tauc": 0.4}})");
  ASSERT_TRUE(preset.ok()) << preset.error().message;
  EXPECT_EQ(preset->params.R, 0.7);
  EXPECT_EQ(preset->params.tauC, 0.5);  // the misspelt key did not set it
  const auto& w = preset->warnings;
  auto has = [&](const std::string& s) { return std::find(w.begin(), w.end(), s) != w.end(); };
  EXPECT_TRUE(has("plant.tauC: missing, default 0.5 kept"));
  EXPECT_TRUE(has("plant.tauc: unknown key, ignored"));
  EXPECT_TRUE(has("plant.countsPerRev: missing, default 2000 kept"));
  EXPECT_FALSE(has("plant.R: missing, default 0.6 kept"));
}

TEST(PlantPreset, BadFieldsAreErrorsNamingThem) {
  auto errorOf = [](const char* text) {
    auto preset = pl::presetFromJson(text);
    EXPECT_FALSE(preset.ok()) << text;
    return preset.ok() ? std::string() : preset.error().message;
  };
  EXPECT_EQ(errorOf(R"({"plant": {"R": "0.6"}})"), "plant.R: expected a number, got a string");
  EXPECT_EQ(errorOf(R"({"plant": {"J": 0}})"), "plant.J: must be positive");
  EXPECT_EQ(errorOf(R"({"plant": {"deadBand": 75}})"), "plant.deadBand: must be in [0, 50] %");
  EXPECT_EQ(errorOf(R"({"plant": {"countsPerRev": 2000.5}})"),
            "plant.countsPerRev: 2000.5 is not an integer, allowed an integer in [1, 2147483647]");
  EXPECT_EQ(errorOf(R"({"plant": {"countsPerRev": -4}})"),
            "plant.countsPerRev: -4 is out of range, allowed an integer in [1, 2147483647]");
  EXPECT_EQ(errorOf(R"({"plant": {"seed": -1}})"),
            "plant.seed: -1 is out of range, allowed an integer in [0, 4294967295]");
  EXPECT_EQ(errorOf(R"({"name": 3, "plant": {}})"), "name: expected a string, got a number");
  EXPECT_EQ(errorOf(R"({"motor": {}})"), "plant: missing");
  EXPECT_EQ(errorOf(R"({"plant": [1]})"), "plant: expected an object, got an array");
  EXPECT_EQ(errorOf("[]"), "a plant preset must be a JSON object");
}

TEST(PlantPreset, FileErrorsNameFileLineAndColumn) {
  const std::string path = ::testing::TempDir() + "motorlab_bad_preset.json";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fputs("{\n  \"plant\": {\n    \"R\": 0.6,\n    \"L\": ,\n  }\n}\n", f);
    std::fclose(f);
  }
  auto preset = pl::loadPreset(path);
  ASSERT_FALSE(preset.ok());
  EXPECT_EQ(preset.error().message.rfind(path + ": line 4, column 10: syntax error", 0), 0u)
      << preset.error().message;

  // A semantic error in a file keeps the file name too.
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fputs(R"({"plant": {"R": -1}})", f);
    std::fclose(f);
  }
  preset = pl::loadPreset(path);
  ASSERT_FALSE(preset.ok());
  EXPECT_EQ(preset.error().message, path + ": plant.R: must be positive");
  std::remove(path.c_str());
}

TEST(PlantPreset, WriteThenLoadRoundTrips) {
  pl::Preset preset;
  preset.name = "custom";
  preset.params.J = 0.0625;
  preset.params.loadTorque = 0.125;
  preset.params.seed = 4000000000u;
  auto back = pl::presetFromJson(pl::presetToJson(preset));
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(back->warnings.empty());
  EXPECT_EQ(back->name, "custom");
  EXPECT_EQ(back->params.J, 0.0625);
  EXPECT_EQ(back->params.loadTorque, 0.125);
  EXPECT_EQ(back->params.seed, 4000000000u);
}

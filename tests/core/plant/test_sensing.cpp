// What the current-sensing bridge gives the ADC (core/plant "sensing"): each expected code is
// worked out here from the sensor chain's datasheet arithmetic, not read back from the plant.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/plant/plant.hpp"
#include "core/plant/preset_json.hpp"

namespace pl = motorlab::plant;

namespace {

constexpr double kTs = 0.02;

// An ideal 12-bit ADC on a 3 V reference: code = round(v / (3 / 4096)), clipped to 0..4095.
double code(double volts) {
  const double c = std::floor(volts / 3.0 * 4096.0 + 0.5);
  return std::fmin(std::fmax(c, 0.0), 4095.0);
}

}  // namespace

TEST(Sensing, ACurrentHeldAtRestReadsThroughTheSensorChain) {
  // GIVEN the default rig at 2.3 % duty: above the 2 % dead band, below breakaway (2.48 %), so
  // the wheel holds and the current settles at V/R = 24 * 0.023 / 0.6 = 0.92 A (L/R = 2.5 ms).
  pl::Plant<double> plant;
  plant.step(2.3, kTs);
  plant.step(2.3, kTs);
  // WHEN a third period runs (the rise long over: exp(-16)).
  plant.step(2.3, kTs);
  // THEN both channels read the ideal codes: 1.5 V + 45 mV/A * 0.92 A, and 24 V through 1:10.
  EXPECT_TRUE(plant.stuck());
  EXPECT_NEAR(plant.sampledCurrent(), 0.92, 1e-6);
  EXPECT_EQ(plant.currentSenseCode(), code(1.5 + 0.045 * 0.92));
  EXPECT_EQ(plant.supplySenseCode(), code(2.4));
  EXPECT_NEAR(plant.sampledSupply(), 24.0, 1e-12);
}

TEST(Sensing, TheFirstPeriodAveragesTheCurrentsRiseAtItsConversionInstants) {
  // 20 conversions 1 ms apart, the last at the period's end: i(t) = 0.92 (1 - exp(-t / 2.5 ms)).
  pl::Plant<double> plant;
  plant.step(2.3, kTs);
  double mean = 0;
  for (int j = 1; j <= 20; ++j) mean += 0.92 * (1.0 - std::exp(-(1e-3 * j) / 2.5e-3)) / 20.0;
  EXPECT_NEAR(plant.sampledCurrent(), mean, 1e-6);
}

TEST(Sensing, APeriodRunInSlicesConvertsAtTheSameInstants) {
  // The host board runs the motor in 1 ms slices of its 20 ms period: the conversions keep their
  // 1 ms spacing across the slices, so the period's mean is the first period's of the test above.
  pl::Plant<double> plant;
  for (int slice = 0; slice < 20; ++slice) plant.advance(2.3, 1e-3, kTs);
  plant.finishSensePeriod();
  double mean = 0;
  for (int j = 1; j <= 20; ++j) mean += 0.92 * (1.0 - std::exp(-(1e-3 * j) / 2.5e-3)) / 20.0;
  EXPECT_NEAR(plant.sampledCurrent(), mean, 1e-6);
  // And the codes are the whole-period step's, period after period.
  pl::Plant<double> whole;
  whole.step(2.3, kTs);
  EXPECT_EQ(plant.currentSenseCode(), whole.currentSenseCode());
  for (int period = 0; period < 3; ++period) {
    for (int slice = 0; slice < 4; ++slice) plant.advance(30.0, 5e-3, kTs);
    plant.finishSensePeriod();
    whole.step(30.0, kTs);
    EXPECT_EQ(plant.currentSenseCode(), whole.currentSenseCode()) << period;
    EXPECT_EQ(plant.supplySenseCode(), whole.supplySenseCode()) << period;
  }
  // The pins' voltage: code * 3 V / 4096.
  EXPECT_DOUBLE_EQ(plant.codeVolts(2048.0), 1.5);
}

TEST(Sensing, ReadingsClipAtTheAdcsRange) {
  pl::PlantParams<double> p;
  p.currentSenseGain = 2.0;  // [V/A]: -0.92 A puts the output at 1.5 - 1.84 V < 0
  pl::Plant<double> plant;
  ASSERT_TRUE(plant.configure(p).ok());
  plant.step(-2.3, kTs);
  plant.step(-2.3, kTs);
  EXPECT_EQ(plant.currentSenseCode(), 0.0);
  p.currentSenseGain = 0.045;
  p.supplySenseRatio = 0.5;  // 12 V at the pin: full scale
  ASSERT_TRUE(plant.configure(p).ok());
  plant.step(0.0, kTs);
  EXPECT_EQ(plant.supplySenseCode(), 4095.0);
}

TEST(Sensing, NoiseAveragesOverTheConversionsAndDithersTheQuantisation) {
  // GIVEN 50 mA of noise per conversion (3 LSB at 45 mV/A: 1 LSB = 16.3 mA) on 0.92 A.
  pl::PlantParams<double> p;
  p.currentSenseNoise = 0.05;
  pl::Plant<double> plant;
  ASSERT_TRUE(plant.configure(p).ok());
  plant.step(2.3, kTs);
  std::vector<double> amps;
  for (int k = 0; k < 2000; ++k) {
    plant.step(2.3, kTs);
    amps.push_back((plant.currentSenseCode() * 3.0 / 4096.0 - 1.5) / 0.045);
  }
  const auto n = static_cast<double>(amps.size());
  double mean = 0, var = 0;
  for (double a : amps) mean += a / n;
  for (double a : amps) var += (a - mean) * (a - mean) / (n - 1);
  // THEN the period means are unbiased to a fraction of an LSB, and their spread is the
  // conversions' noise over sqrt(20) (plus the quantisation's LSB^2 / 12, over 20).
  const double lsb = 3.0 / 4096.0 / 0.045;
  EXPECT_NEAR(mean, 0.92, 0.1 * lsb);
  const double expected = std::sqrt((0.05 * 0.05 + lsb * lsb / 12.0) / 20.0);
  EXPECT_NEAR(std::sqrt(var), expected, 0.1 * expected);
}

TEST(Sensing, SensorNoiseLeavesTheEncodersNoiseAndTheMotionAsTheyWere) {
  pl::PlantParams<double> quiet;
  quiet.encoderNoiseCounts = 0.5;
  quiet.speedNoise = 0.01;
  pl::PlantParams<double> noisy = quiet;
  noisy.currentSenseNoise = 0.08;
  noisy.supplySenseNoise = 0.003;
  pl::Plant<double> a, b;
  ASSERT_TRUE(a.configure(quiet).ok());
  ASSERT_TRUE(b.configure(noisy).ok());
  for (int k = 0; k < 300; ++k) {
    const double duty = (k / 40) % 2 == 0 ? 45.0 : -30.0;
    a.step(duty, kTs);
    b.step(duty, kTs);
    ASSERT_EQ(a.encoderCounts(), b.encoderCounts()) << k;
    ASSERT_EQ(a.measuredSpeed(), b.measuredSpeed()) << k;
    ASSERT_EQ(a.position(), b.position()) << k;
  }
}

TEST(Sensing, TheSupplyReadsItsDroop) {
  // A sagging supply (0.1 Ω) at 2.3 % duty, held: V = 0.023 (24 - 0.1 i), i = V / R.
  pl::PlantParams<double> p;
  p.supplyResistance = 0.1;
  pl::Plant<double> plant;
  ASSERT_TRUE(plant.configure(p).ok());
  for (int k = 0; k < 3; ++k) plant.step(2.3, kTs);
  const double i = 0.023 * 24.0 / (0.6 + 0.023 * 0.1);  // fixed point of i = 0.023 (24 - 0.1 i) / R
  EXPECT_NEAR(plant.sampledCurrent(), i, 1e-6);
  EXPECT_NEAR(plant.sampledSupply(), 24.0 - 0.1 * i, 1e-6);
}

TEST(Sensing, FloatMatchesDouble) {
  pl::PlantParams<float> pf;
  pl::Plant<float> f;
  pl::Plant<double> d;
  ASSERT_TRUE(f.configure(pf).ok());
  for (int k = 0; k < 100; ++k) {
    const double duty = (k / 25) % 2 == 0 ? 30.0 : -20.0;
    f.step(static_cast<float>(duty), static_cast<float>(kTs));
    d.step(duty, kTs);
    ASSERT_NEAR(f.currentSenseCode(), d.currentSenseCode(), 1.0) << k;  // one LSB of rounding
    ASSERT_NEAR(f.supplySenseCode(), d.supplySenseCode(), 0.0) << k;
  }
}

TEST(Sensing, ValidationNamesTheSensorParameter) {
  const auto message = [](void (*change)(pl::PlantParams<double>&)) {
    pl::PlantParams<double> p;
    change(p);
    return std::string(pl::validate(p).message);
  };
  EXPECT_EQ(message([](auto& p) { p.currentSenseGain = 0; }),
            "plant.currentSenseGain: must be positive");
  EXPECT_EQ(message([](auto& p) { p.currentSenseOffset = 3.5; }),
            "plant.currentSenseOffset: must be in [0, adcReference] V");
  EXPECT_EQ(message([](auto& p) { p.currentSenseNoise = -1; }),
            "plant.currentSenseNoise: must not be negative");
  EXPECT_EQ(message([](auto& p) { p.supplySenseRatio = 1.5; }),
            "plant.supplySenseRatio: must be in (0, 1]");
  EXPECT_EQ(message([](auto& p) { p.supplySenseNoise = -1; }),
            "plant.supplySenseNoise: must not be negative");
  EXPECT_EQ(message([](auto& p) { p.adcReference = 0; }), "plant.adcReference: must be positive");
  EXPECT_EQ(message([](auto& p) { p.adcBits = 20; }), "plant.adcBits: must be in [6, 16]");
  EXPECT_EQ(message([](auto& p) { p.adcSamplesPerPeriod = 0; }),
            "plant.adcSamplesPerPeriod: must be in [1, 1000]");
  EXPECT_EQ(message([](auto& p) { p.currentSenseGain = NAN; }), "plant: a parameter is not finite");
}

TEST(SensingPreset, TheCartDiffersFromBothOtherRigs) {
  auto cart = pl::loadPreset(MOTORLAB_RESOURCES_DIR "/plants/cart_18v.json");
  ASSERT_TRUE(cart.ok()) << cart.error().message;
  EXPECT_TRUE(cart->warnings.empty()) << cart->warnings.front();
  for (const char* other : {"default", "heavy_load"}) {
    auto o = pl::loadPreset(std::string(MOTORLAB_RESOURCES_DIR "/plants/") + other + ".json");
    ASSERT_TRUE(o.ok());
    EXPECT_TRUE(o->warnings.empty()) << other << ": " << o->warnings.front();
    const auto& a = cart->params;
    const auto& b = o->params;
    EXPECT_NE(a.R, b.R) << other;
    EXPECT_NE(a.Ke, b.Ke) << other;
    EXPECT_NE(a.J, b.J) << other;
    EXPECT_NE(a.tauC, b.tauC) << other;
    EXPECT_NE(a.loadTorque, b.loadTorque) << other;
    EXPECT_NE(a.encoderNoiseCounts, b.encoderNoiseCounts) << other;
    EXPECT_NE(a.currentSenseNoise, b.currentSenseNoise) << other;
  }
}

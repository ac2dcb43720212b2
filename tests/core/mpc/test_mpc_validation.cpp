// Every invalid parameter is refused with an error that names it, and the running controller
// stays as it was.
#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <string>

#include "core/model/paper_model.hpp"
#include "core/mpc/mpc.hpp"

namespace mpc = motorlab::mpc;
namespace model = motorlab::model;
using motorlab::ErrorCode;
using Config = mpc::HostMpc::Config;
using Model = mpc::HostMpc::Model;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

Model discretePaper() {
  Model d;
  EXPECT_TRUE(model::c2dZoh(model::paperModel<Model>(), 0.02, d).ok());
  return d;
}

struct Case {
  const char* name;
  std::function<void(Model&, Config&)> mutate;
  ErrorCode code;
  const char* mentions;  // the message must name the parameter
};

class Invalid : public ::testing::TestWithParam<Case> {};

mpc::HostMpc::InputVector in(double v) { return mpc::HostMpc::InputVector::Constant(1, v); }
mpc::HostMpc::OutputVector out(double a, double b) {
  mpc::HostMpc::OutputVector v(2);
  v << a, b;
  return v;
}

}  // namespace

TEST_P(Invalid, IsRefusedByNameAndTheOldControllerKeepsRunning) {
  auto c = std::make_unique<mpc::HostMpc>();
  ASSERT_TRUE(c->setup(discretePaper(), {}).ok());
  const double kyBefore = c->Ky()(0, 0);

  Model m = discretePaper();
  Config cfg;
  GetParam().mutate(m, cfg);
  const motorlab::Status s = c->setup(m, cfg);
  EXPECT_EQ(s.code, GetParam().code) << s.message;
  EXPECT_NE(std::strstr(s.message, GetParam().mentions), nullptr)
      << "message '" << s.message << "' does not name '" << GetParam().mentions << "'";
  // The previous, valid design is untouched and still steps.
  EXPECT_TRUE(c->isSetUp());
  EXPECT_EQ(c->Ky()(0, 0), kyBefore);
  mpc::HostMpc::Result r;
  EXPECT_TRUE(c->step(mpc::HostMpc::StateVector::Zero(4), out(0, 0), out(2, 0), r).ok());
}

INSTANTIATE_TEST_SUITE_P(
    Mpc, Invalid,
    ::testing::Values(
        Case{"NcAboveNp", [](Model&, Config& c) { c.np = 3; c.nc = 4; }, ErrorCode::kInvalidArgument, "Nc must not exceed Np"},
        Case{"NpAboveMax", [](Model&, Config& c) { c.np = 61; }, ErrorCode::kExceedsCapacity, "Np"},
        Case{"NcAboveMax", [](Model&, Config& c) { c.np = 40; c.nc = 11; }, ErrorCode::kExceedsCapacity, "Nc"},
        Case{"NpZero", [](Model&, Config& c) { c.np = 0; }, ErrorCode::kInvalidArgument, "Np"},
        Case{"NcZero", [](Model&, Config& c) { c.nc = 0; }, ErrorCode::kInvalidArgument, "Nc"},
        Case{"RZero", [](Model&, Config& c) { c.inputWeight = 0; }, ErrorCode::kInvalidArgument, "R"},
        Case{"RNegative", [](Model&, Config& c) { c.inputWeight = -0.1; }, ErrorCode::kInvalidArgument, "R"},
        Case{"RNaN", [](Model&, Config& c) { c.inputWeight = kNaN; }, ErrorCode::kInvalidArgument, "R"},
        Case{"NegativeWeight", [](Model&, Config& c) { c.outputWeight = out(1, -0.5); }, ErrorCode::kInvalidArgument, "outputWeight"},
        Case{"AllWeightsZero", [](Model&, Config& c) { c.outputWeight = out(0, 0); }, ErrorCode::kInvalidArgument, "outputWeight"},
        Case{"WeightNaN", [](Model&, Config& c) { c.outputWeight = out(kNaN, 0); }, ErrorCode::kNotFinite, "outputWeight"},
        Case{"WeightWrongSize", [](Model&, Config& c) { c.outputWeight = mpc::HostMpc::OutputVector::Ones(1); }, ErrorCode::kDimensionMismatch, "outputWeight"},
        Case{"ModelNaN", [](Model& m, Config&) { m.A(2, 1) = kNaN; }, ErrorCode::kNotFinite, "A"},
        Case{"ModelInf", [](Model& m, Config&) { m.C(0, 0) = kInf; }, ErrorCode::kNotFinite, "C"},
        Case{"ModelBWrongRows", [](Model& m, Config&) { m.B = mpc::HostMpc::Model::MatrixB::Ones(3, 1); }, ErrorCode::kDimensionMismatch, "B"},
        Case{"ModelContinuous", [](Model& m, Config&) { m.ts = 0; }, ErrorCode::kInvalidArgument, "discrete"},
        Case{"ModelDiverges", [](Model& m, Config&) { m.A(0, 0) = 1e12; }, ErrorCode::kNotFinite, "grows without bound"},
        Case{"UMinAboveUMax", [](Model&, Config& c) { c.uMin = in(50); c.uMax = in(10); }, ErrorCode::kInfeasibleBounds, "uMin is above uMax"},
        Case{"DuMinAboveDuMax", [](Model&, Config& c) { c.duMin = in(5); c.duMax = in(-5); }, ErrorCode::kInfeasibleBounds, "duMin is above duMax"},
        Case{"DuRangeExcludesZero", [](Model&, Config& c) { c.duMin = in(1); c.duMax = in(5); }, ErrorCode::kInfeasibleBounds, "include 0"},
        Case{"YMinAboveYMax", [](Model&, Config& c) { c.yMin = out(3, -kInf); c.yMax = out(1, kInf); c.outputConstraintSteps = 2; }, ErrorCode::kInfeasibleBounds, "yMin is above yMax"},
        Case{"UBoundNaN", [](Model&, Config& c) { c.uMax = in(kNaN); }, ErrorCode::kNotFinite, "uMin/uMax"},
        Case{"UBoundWrongSize", [](Model&, Config& c) { c.uMax = mpc::HostMpc::InputVector::Ones(1); c.uMin = mpc::HostMpc::InputVector::Ones(1); c.yMax = mpc::HostMpc::OutputVector::Ones(1); }, ErrorCode::kDimensionMismatch, "yMin/yMax"},
        Case{"MaxIterationsZero", [](Model&, Config& c) { c.maxIterations = 0; }, ErrorCode::kInvalidArgument, "maxIterations"},
        Case{"ToleranceZero", [](Model&, Config& c) { c.tolerance = 0; }, ErrorCode::kInvalidArgument, "tolerance"},
        Case{"OutputStepsAboveNp", [](Model&, Config& c) { c.np = 5; c.nc = 2; c.outputConstraintSteps = 6; }, ErrorCode::kInvalidArgument, "outputConstraintSteps"},
        Case{"OutputStepsAboveMax", [](Model&, Config& c) { c.outputConstraintSteps = 9; }, ErrorCode::kExceedsCapacity, "outputConstraintSteps"}),
    [](const ::testing::TestParamInfo<Case>& p) { return std::string(p.param.name); });

TEST(MpcMisuse, StepBeforeSetupAndBadStepInputsAreErrorsNotCrashes) {
  auto c = std::make_unique<mpc::HostMpc>();
  mpc::HostMpc::Result r;
  motorlab::Status s = c->step(mpc::HostMpc::StateVector::Zero(4), out(0, 0), out(2, 0), r);
  EXPECT_EQ(s.code, ErrorCode::kNotSetUp);
  ASSERT_TRUE(c->setup(discretePaper(), {}).ok());
  s = c->step(mpc::HostMpc::StateVector::Zero(3), out(0, 0), out(2, 0), r);
  EXPECT_EQ(s.code, ErrorCode::kDimensionMismatch);
  s = c->step(mpc::HostMpc::StateVector::Zero(4), out(kNaN, 0), out(2, 0), r);
  EXPECT_EQ(s.code, ErrorCode::kNotFinite);
  mpc::HostMpc::PredVector traj = mpc::HostMpc::PredVector::Zero(10);
  s = c->stepPreview(mpc::HostMpc::StateVector::Zero(4), out(0, 0), traj, r);
  EXPECT_EQ(s.code, ErrorCode::kDimensionMismatch);
  EXPECT_NE(std::strstr(s.message, "trajectory"), nullptr);
}

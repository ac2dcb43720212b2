// Preprocessing against golden values from scipy.signal (golden_filters.py, run at build time).
#include <gtest/gtest.h>

#include "core/ident/preprocess.hpp"
#include "golden_filters.hpp"

namespace motorlab::ident {
namespace {

Eigen::VectorXd vec(const double* p, int n) {
  return Eigen::Map<const Eigen::VectorXd>(p, n);
}
const Eigen::VectorXd kSignal = vec(kX, kXSize);

void expectClose(const Eigen::VectorXd& got, const double* want, int n, double tol,
                 const char* what) {
  ASSERT_EQ(got.size(), n) << what;
  const double err = (got - vec(want, n)).cwiseAbs().maxCoeff();
  EXPECT_LT(err, tol) << what;
}

TEST(IdentPreprocess, ButterworthCoefficientsMatchScipy) {
  Expected<TransferFunction> b4 = butterworth(4, 0.2);
  ASSERT_TRUE(b4.ok());
  expectClose(b4->b, kButter4B, kButter4BSize, 1e-14, "butter(4, 0.2) b");
  expectClose(b4->a, kButter4A, kButter4ASize, 1e-13, "butter(4, 0.2) a");
  Expected<TransferFunction> b3 = butterworth(3, 0.35);
  ASSERT_TRUE(b3.ok());
  expectClose(b3->b, kButter3B, kButter3BSize, 1e-14, "butter(3, 0.35) b");
  expectClose(b3->a, kButter3A, kButter3ASize, 1e-13, "butter(3, 0.35) a");
}

TEST(IdentPreprocess, FiltfiltMatchesScipy) {
  Expected<TransferFunction> b4 = butterworth(4, 0.2);
  Expected<Eigen::VectorXd> y4 = filtfilt(b4.value(), kSignal);
  ASSERT_TRUE(y4.ok());
  expectClose(y4.value(), kFiltfiltButter4, kFiltfiltButter4Size, 1e-11, "filtfilt butter 4");
  Expected<Eigen::VectorXd> y3 = filtfilt(butterworth(3, 0.35).value(), kSignal);
  ASSERT_TRUE(y3.ok());
  expectClose(y3.value(), kFiltfiltButter3, kFiltfiltButter3Size, 1e-11, "filtfilt butter 3");
}

TEST(IdentPreprocess, SosfiltfiltMatchesScipy) {
  Expected<Eigen::VectorXd> y6 = sosfiltfilt(butterworthSos(6, 0.05).value(), kSignal);
  ASSERT_TRUE(y6.ok());
  expectClose(y6.value(), kSosfiltfiltButter6, kSosfiltfiltButter6Size, 1e-10,
              "sosfiltfilt butter 6");
  Expected<Eigen::VectorXd> y5 = sosfiltfilt(butterworthSos(5, 0.1).value(), kSignal);
  ASSERT_TRUE(y5.ok());
  expectClose(y5.value(), kSosfiltfiltButter5, kSosfiltfiltButter5Size, 1e-10,
              "sosfiltfilt butter 5 (odd order)");
}

TEST(IdentPreprocess, Chebyshev1MatchesScipy) {
  Expected<Sos> sos = chebyshev1Sos(4, 0.5, 0.3);
  ASSERT_TRUE(sos.ok());
  // Multiply the sections out and compare with scipy's transfer-function form.
  Eigen::VectorXd b = Eigen::VectorXd::Ones(1), a = Eigen::VectorXd::Ones(1);
  auto conv = [](const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
    Eigen::VectorXd r = Eigen::VectorXd::Zero(x.size() + y.size() - 1);
    for (Eigen::Index i = 0; i < x.size(); ++i) r.segment(i, y.size()) += x[i] * y;
    return r;
  };
  for (Eigen::Index s = 0; s < sos->rows(); ++s) {
    b = conv(b, sos->row(s).head(3).transpose());
    a = conv(a, sos->row(s).tail(3).transpose());
  }
  expectClose(b, kCheby4B, kCheby4BSize, 1e-13, "cheby1 b");
  expectClose(a, kCheby4A, kCheby4ASize, 1e-12, "cheby1 a");
}

TEST(IdentPreprocess, SavitzkyGolayMatchesScipy) {
  Expected<Eigen::VectorXd> s0 = savgol(kSignal, 11, 3);
  ASSERT_TRUE(s0.ok());
  expectClose(s0.value(), kSavgol11p3, kSavgol11p3Size, 1e-10, "savgol 11/3");
  Expected<Eigen::VectorXd> s1 = savgol(kSignal, 21, 2, 1, 0.01);
  ASSERT_TRUE(s1.ok());
  expectClose(s1.value(), kSavgol21p2d1, kSavgol21p2d1Size, 1e-8, "savgol 21/2 deriv 1");
  Expected<Eigen::VectorXd> s2 = savgol(kSignal, 7, 4, 2, 0.01);
  ASSERT_TRUE(s2.ok());
  expectClose(s2.value(), kSavgol7p4d2, kSavgol7p4d2Size, 1e-5, "savgol 7/4 deriv 2");
  expectClose(gradient(kSignal, 0.01), kGradient, kGradientSize, 1e-10, "gradient");
}

TEST(IdentPreprocess, DecimateMatchesScipy) {
  Expected<Eigen::VectorXd> d4 = decimate(kSignal, 4);
  ASSERT_TRUE(d4.ok());
  expectClose(d4.value(), kDecimate4, kDecimate4Size, 1e-10, "decimate 4");
  Expected<Eigen::VectorXd> d10 = decimate(kSignal, 10);
  ASSERT_TRUE(d10.ok());
  expectClose(d10.value(), kDecimate10, kDecimate10Size, 1e-9, "decimate 10");
}

Dataset smallDataset() {
  Dataset d;
  const int n = 200;
  d.time = Eigen::VectorXd::LinSpaced(n, 0.0, 0.01 * (n - 1));
  d.u = kSignal.head(n).transpose();
  d.y.resize(1, n);
  for (int k = 0; k < n; ++k) d.y(0, k) = 0.5 * d.time[k] * d.time[k] + 1.0;  // position [m]
  d.ts = 0.01;
  d.inputs = {{"duty", "%"}};
  d.outputs = {{"position", "m"}};
  return d;
}

TEST(IdentPreprocess, TrimOffsetsSpeedAndDecimateDatasets) {
  Dataset d = smallDataset();
  Expected<Dataset> t = trimTime(d, 0.5, 1.0);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->size(), 50);
  EXPECT_NEAR(t->time[0], 0.5, 1e-12);
  Expected<Dataset> bad = trim(d, 10, 11);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("at least 2"), std::string::npos);

  // Speed of p = t^2 / 2 + 1 is t: exact for a quadratic Savitzky-Golay derivative.
  ASSERT_EQ(appendSpeedFromPosition(d, 0, "speed", 11, 2).code, ErrorCode::kOk);
  ASSERT_EQ(d.ny(), 2);
  EXPECT_EQ(d.outputs[1].unit, "m/s");
  EXPECT_LT((d.y.row(1).transpose() - d.time).cwiseAbs().maxCoeff(), 1e-9);

  Dataset e = smallDataset();
  const Eigen::VectorXd off = removeOffsets(e, OffsetMode::kMean);
  EXPECT_NEAR(e.u.mean(), 0.0, 1e-12);
  EXPECT_NEAR(e.y.mean(), 0.0, 1e-12);
  EXPECT_NEAR(off[0], kSignal.head(200).mean(), 1e-12);
  ASSERT_NE(e.meta("offsets"), nullptr);

  Dataset f = smallDataset();
  Expected<Dataset> g = decimateDataset(f, 4);
  ASSERT_TRUE(g.ok()) << g.error().message;
  EXPECT_EQ(g->size(), 50);
  EXPECT_DOUBLE_EQ(g->ts, 0.04);
  EXPECT_DOUBLE_EQ(g->time[1], f.time[4]);
  // Each channel is decimate()'s (the golden-checked filter above) to the last bit, from a row of
  // the dataset read in place; names, units and provenance are the dataset's.
  const Eigen::VectorXd u4 = decimate(f.u.row(0).transpose(), 4).value();
  const Eigen::VectorXd y4 = decimate(f.y.row(0).transpose(), 4).value();
  EXPECT_EQ(g->u.row(0).transpose(), u4);
  EXPECT_EQ(g->y.row(0).transpose(), y4);
  EXPECT_EQ(g->outputs[0].name, "position");
  EXPECT_EQ(g->inputs[0].unit, "%");
  ASSERT_NE(g->meta("decimated"), nullptr);
  Expected<Dataset> same = decimateDataset(f, 1);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->u, f.u);
  EXPECT_EQ(same->y, f.y);
  Dataset broken = smallDataset();
  broken.y(0, 7) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(decimateDataset(broken, 4).error().code, ErrorCode::kNotFinite);

  Dataset h = smallDataset();
  ASSERT_EQ(lowpassDataset(h, 2, 10.0).code, ErrorCode::kOk);
  EXPECT_LT((h.y - f.y).cwiseAbs().maxCoeff(), 1e-3);  // a smooth output passes unchanged
}

TEST(IdentPreprocess, BadArgumentsAreErrors) {
  EXPECT_NE(butterworth(0, 0.2).error().message.find("order 0"), std::string::npos);
  EXPECT_NE(butterworth(4, 1.0).error().message.find("inside (0, 1)"), std::string::npos);
  EXPECT_NE(savgol(kSignal, 10, 2).error().message.find("must be odd"), std::string::npos);
  EXPECT_NE(savgol(kSignal, 5, 5).error().message.find("polyorder"), std::string::npos);
  EXPECT_NE(savgol(kSignal.head(5), 7, 2).error().message.find("longer than the signal"),
            std::string::npos);
  Expected<Eigen::VectorXd> shortf = filtfilt(butterworth(4, 0.2).value(), kSignal.head(10));
  ASSERT_FALSE(shortf.ok());
  EXPECT_NE(shortf.error().message.find("needs more than 15"), std::string::npos)
      << shortf.error().message;
  Eigen::VectorXd nan = kSignal;
  nan[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(filtfilt(butterworth(2, 0.2).value(), nan).error().code, ErrorCode::kNotFinite);
  EXPECT_NE(decimate(kSignal, 0).error().message.find("factor"), std::string::npos);
}

}  // namespace
}  // namespace motorlab::ident

// Why the friction-aware fit keeps order 2 on EMPS up to order 3, the friction-free linear start
// at order 4, and where the linear order-4 fit's lead comes from (BENCHMARKS.md, Must show 6): the figures behind the evidence, printed. 50 Hz as the
// tests (tests/core/ident/test_friction_fit.cpp). Not a test.
#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>
#include <cstdio>
#include <string>

#include "core/ident/friction.hpp"
#include "core/ident/identify.hpp"
#include "core/ident/preprocess.hpp"
#include "core/ident/validate.hpp"
#include "core/model/analysis.hpp"

namespace ident = motorlab::ident;
namespace model = motorlab::model;

namespace {

constexpr double kTs = 0.02;

ident::Dataset load(const char* file, const char* input = "force_in_N",
                    const char* output = "position_m") {
  ident::CsvOptions o;
  o.time_column = "time_s";
  o.input_columns = {input};
  o.output_columns = {output};
  auto d = ident::readCsv(std::string(MOTORLAB_EMPS_DIR) + "/" + file, o);
  if (!d.ok()) {
    std::fprintf(stderr, "%s\n", d.error().message.c_str());
    std::exit(1);
  }
  return ident::decimateDataset(d.value(), 20).value();
}

void printPoles(const model::StateSpaceXd& m) {
  const Eigen::VectorXcd z = Eigen::EigenSolver<Eigen::MatrixXd>(m.A).eigenvalues();
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    const std::complex<double> s = std::log(z[i]) / kTs;
    std::printf("  z = %.5f%+.5fi (%.3f Hz, damping %.3f)\n", z[i].real(), z[i].imag(),
                std::abs(s.imag()) / (2 * M_PI), std::abs(s) > 0 ? -s.real() / std::abs(s) : 0.0);
  }
}

double stick(const model::StateSpaceXd& m, const ident::FrictionModel& f, const ident::Dataset& d) {
  auto c = ident::simulateWithFriction(m, f, d.u, d.y);
  return c.ok() && !c->diverged ? c->fit[0] : -INFINITY;
}

}  // namespace

int main() {
  const ident::Dataset est = load("emps_estimation.csv"), val = load("emps_validation.csv");
  // (1) One reference for both runs: the estimation run's position as a predictor of the
  // validation run's.
  const ident::Dataset refEst = load("emps_estimation.csv", "force_in_N", "reference_m");
  const ident::Dataset refVal = load("emps_validation.csv", "force_in_N", "reference_m");
  std::printf("reference: largest difference between the runs %.3g m\n",
              (refEst.y - refVal.y).cwiseAbs().maxCoeff());
  std::printf("the estimation run's position predicts the validation run's at %.2f %%\n",
              ident::fitPercent(val.y, est.y)[0]);

  // (2) Our linear fits (force offset removed, integrator pinned) and the friction-aware fits.
  const double mu = est.u.mean();
  ident::Dataset centred = est;
  centred.u.array() -= mu;
  ident::FrictionModel physicsLevels;
  for (int order : {2, 3, 4}) {
    ident::IdentifyOptions io;
    io.order = order;
    io.pem.integrators = 1;
    auto linear = ident::identify(centred, io);
    auto cl = ident::compare(linear->discrete(), (val.u.array() - mu).matrix(), val.y);
    std::printf("order %d linear: estimation %.2f %%, validation %.2f %%\n", order, linear->fit[0],
                cl->fit[0]);
    printPoles(linear->discrete());
    ident::FrictionFitOptions fo;
    fo.identify = io;
    fo.iterations = 3;
    auto fit = ident::identifyWithFriction(est, fo);
    if (!fit.ok()) {
      std::printf("order %d friction-aware: %s\n", order, fit.error().message.c_str());
      continue;
    }
    if (order == 2) physicsLevels = fit->friction;
    std::printf(
        "order %d friction-aware: nx %d, levels %+.3f / %+.3f, estimation %.2f %%, "
        "validation %.2f %%\n",
        order, fit->discrete.nx(), fit->friction.levelPositive, fit->friction.levelNegative,
        stick(fit->discrete, fit->friction, est), stick(fit->discrete, fit->friction, val));
    for (const std::string& note : fit->notes) std::printf("  %s\n", note.c_str());
  }

  // (3) The oracle: the friction in the input from the measured direction (order 2's levels),
  // linear fits on it, simulated linearly and with the stick logic.
  ident::FrictionFitOptions defaults;
  ident::Dataset work = est;
  work.u.row(0) = ident::effectiveInput(est, physicsLevels, defaults).transpose();
  const Eigen::MatrixXd valEffective =
      ident::effectiveInput(val, physicsLevels, defaults).transpose();
  for (int order : {2, 3, 4}) {
    ident::IdentifyOptions io;
    io.order = order;
    io.pem.integrators = 1;
    auto linear = ident::identify(work, io);
    if (!linear.ok()) continue;
    auto c = ident::compare(linear->discrete(), valEffective, val.y);
    std::printf(
        "oracle order %d: estimation %.2f %%, validation %.2f %% (with the stick logic "
        "%.2f %%)\n",
        order, linear->fit[0], c->fit[0], stick(linear->discrete(), physicsLevels, val));
    printPoles(linear->discrete());
  }

  // (4) The benchmark's reference model (Janot, Gautier, Brunot 2019):
  // M q'' = gtau u - Fv q' - Fc sgn q' - offset.
  const double m = 95.1089, fv = 203.5034, fc = 20.3935, offset = -3.1648, gtau = 35.15;
  model::StateSpaceXd c;
  c.A = (Eigen::MatrixXd(2, 2) << 0, 1, 0, -fv / m).finished();
  c.B = (Eigen::MatrixXd(2, 1) << 0, gtau / m).finished();
  c.C = (Eigen::MatrixXd(1, 2) << 1, 0).finished();
  c.D = Eigen::MatrixXd::Zero(1, 1);
  model::StateSpaceXd d;
  if (!model::c2dZoh(c, kTs, d).ok()) return 1;
  ident::FrictionModel reference;
  reference.levelPositive = (fc + offset) / gtau;
  reference.levelNegative = (-fc + offset) / gtau;
  std::printf(
      "reference model: pole %.5f, levels %+.3f / %+.3f, estimation %.2f %%, validation "
      "%.2f %%\n",
      d.A(1, 1), reference.levelPositive, reference.levelNegative, stick(d, reference, est),
      stick(d, reference, val));
  return 0;
}

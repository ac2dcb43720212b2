// Our side of tools/compare_octave.sh, on a `motorlab-cli replicate` folder:
//   octave_compare_dump REPLICATION_DIR OUT_DIR
// 1. Identification: the replication's estimation experiment through the workflow's own
//    identifyModel (order 4, 8 Hz low-pass, subspace + PEM), timed, scored on the validation
//    experiment; the low-passed estimation data and the raw validation data go to OUT_DIR for
//    Octave's n4sid (rep_est.csv, rep_val.csv: t, duty, position, speed).
// 2. MPC QPs: the replication's model under Table 1 closing a 2 m step on itself, once with
//    Table 1's limits (duty +-100 %, rate +-100 %/sample) and once constrained (duty +-30 %,
//    rate +-3 %/sample). Every step's QP  min 1/2 x'Ex + f'x  s.t.  Mx <= gamma  (E = 2H,
//    x = dU) goes to OUT_DIR/<case>_{E,M,qp}.csv with the controller's applied move, its
//    Hildreth sweeps and time, and the full dU from core/mpc's Hildreth on the same data.
//    The reconstruction is checked: M equals the controller's M(), and the unconstrained
//    optimum's first move equals the controller's move wherever no constraint was active.
// Prints one line per result; exits 1 when a check fails.
#include <QCoreApplication>
#include <QDir>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <vector>

#include <Eigen/Cholesky>

#include "app/workflow/workflow.hpp"
#include "core/ident/preprocess.hpp"
#include "core/mpc/hildreth.hpp"
#include "core/mpc/mpc.hpp"

namespace wf = motorlab::app::workflow;
namespace ident = motorlab::ident;
namespace mpc = motorlab::mpc;
using Clock = std::chrono::steady_clock;

namespace {

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

void writeMatrix(const std::string& path, const Eigen::MatrixXd& m) {
  std::ofstream f(path);
  f.precision(17);
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) f << (j ? "," : "") << m(i, j);
    f << '\n';
  }
}

void writeData(const std::string& path, const ident::Dataset& d) {
  Eigen::MatrixXd m(d.time.size(), 1 + d.u.rows() + d.y.rows());
  m.col(0) = d.time;
  m.middleCols(1, d.u.rows()) = d.u.transpose();
  m.rightCols(d.y.rows()) = d.y.transpose();
  writeMatrix(path, m);
}

bool identification(const QString& dir, const std::string& out) {
  const QString est = QDir(dir).filePath("experiments/estimation.csv");
  const QString val = QDir(dir).filePath("experiments/validation.csv");
  const wf::IdentifySettings s;
  ident::ModelFile model;
  const auto t0 = Clock::now();
  if (const wf::Step st = wf::identifyModel(est, s, model, {}); !st.ok()) {
    std::fprintf(stderr, "identify: %s\n", qPrintable(st.message));
    return false;
  }
  const double ms = msSince(t0);
  Eigen::VectorXd fit;
  bool diverged = false;
  if (const wf::Step st = wf::validateModel(model, val, fit, diverged); !st.ok()) {
    std::fprintf(stderr, "validate: %s\n", qPrintable(st.message));
    return false;
  }
  std::printf(
      "ours   replication order %d (subspace + PEM, %s): time %8.1f ms  "
      "validation fit position %6.2f %%  speed %6.2f %%%s\n",
      s.order,
      s.smoothHz > 0 ? qPrintable(QStringLiteral("%1 Hz low-pass").arg(s.smoothHz)) : "no low-pass",
      ms, fit[0], fit[1], diverged ? " (diverged)" : "");
  auto e = ident::readCsv(est.toStdString());
  auto v = ident::readCsv(val.toStdString());
  if (!e.ok() || !v.ok()) return false;
  // n4sid gets the data our identification got: low-passed only when the settings smooth (the
  // default is off, and a 0 Hz cut-off is refused).
  ident::Dataset smooth = e.value();
  if (s.smoothHz > 0 &&
      ident::lowpassDataset(smooth, 2, s.smoothHz).code != motorlab::ErrorCode::kOk) {
    std::fprintf(stderr, "low-pass at %g Hz refused\n", s.smoothHz);
    return false;
  }
  writeData(out + "/rep_est.csv", smooth);
  writeData(out + "/rep_val.csv", v.value());
  return true;
}

struct QpCase {
  const char* name;
  double uLimit, duLimit;  // [%], [%/sample]
};

bool qps(const QString& dir, const std::string& out, const QpCase& qc) {
  const auto mf = ident::readModelJson(QDir(dir).filePath("models/model.json").toStdString());
  if (!mf.ok()) {
    std::fprintf(stderr, "model: %s\n", mf.error().message.c_str());
    return false;
  }
  const auto dm = mf.value().discrete();
  if (!dm.ok()) return false;
  const motorlab::model::StateSpaceXd& d = dm.value();
  auto controller = std::make_unique<mpc::HostMpc>();
  mpc::HostMpc::Model m;
  m.A = d.A;
  m.B = d.B;
  m.C = d.C;
  m.D = d.D;
  m.ts = d.ts;
  mpc::HostMpc::Config c;  // Table 1: Np 30, Nc 4, R 0.1, weights (1, 0)
  c.outputWeight.resize(2);
  c.outputWeight << 1.0, 0.0;
  c.uMin.setConstant(1, -qc.uLimit);
  c.uMax.setConstant(1, qc.uLimit);
  c.duMin.setConstant(1, -qc.duLimit);
  c.duMax.setConstant(1, qc.duLimit);
  if (const auto st = controller->setup(m, c); !st.ok()) {
    std::fprintf(stderr, "setup: %s\n", st.message);
    return false;
  }
  const int np = c.np, nc = c.nc, nx = d.nx(), ny = d.ny();
  const Eigen::MatrixXd F = controller->F(), Phi = controller->Phi(), H = controller->H();
  const Eigen::MatrixXd E = 2.0 * H;
  // M rebuilt from the row order core/mpc documents: per move j, u <= max, -u <= -min,
  // du <= max, -du <= -min (nu = 1).
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(4 * nc, nc);
  for (int j = 0; j < nc; ++j) {
    for (int l = 0; l <= j; ++l) {
      M(4 * j, l) = 1;
      M(4 * j + 1, l) = -1;
    }
    M(4 * j + 2, j) = 1;
    M(4 * j + 3, j) = -1;
  }
  if (M != Eigen::MatrixXd(controller->M())) {
    std::fprintf(stderr, "%s: M differs from the controller's\n", qc.name);
    return false;
  }
  Eigen::VectorXd qbar(np * ny);
  for (int i = 0; i < np * ny; ++i) qbar[i] = c.outputWeight[i % ny];
  Eigen::VectorXd rs(np * ny);
  for (int i = 0; i < np; ++i) rs.segment(i * ny, ny) << 2.0, 0.0;  // 2 m step
  const Eigen::LLT<Eigen::MatrixXd> llt(E);
  const Eigen::MatrixXd Einv = llt.solve(Eigen::MatrixXd::Identity(nc, nc));
  const Eigen::MatrixXd P = M * Einv * M.transpose();

  const int steps = 250;  // 5 s
  Eigen::MatrixXd rows(steps, nc + M.rows() + 4 + nc);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(nx), xPrev = x;
  double uPrev = 0, worstUnconstrained = 0, worstHildreth = 0;
  std::vector<double> stepUs, qpUs;
  int constrainedSteps = 0;
  for (int k = 0; k < steps; ++k) {
    const Eigen::VectorXd dx = x - xPrev;
    const Eigen::VectorXd y = d.C * x;
    Eigen::VectorXd xa(nx + ny);
    xa << dx, y;
    const Eigen::VectorXd f = -2.0 * Phi.transpose() * qbar.asDiagonal() * (rs - F * xa);
    Eigen::VectorXd gamma(M.rows());
    for (int j = 0; j < nc; ++j) {
      gamma.segment(4 * j, 4) << qc.uLimit - uPrev, qc.uLimit + uPrev, qc.duLimit, qc.duLimit;
    }
    mpc::HostMpc::StateVector dxs = dx;
    mpc::HostMpc::OutputVector ys = y, ref(2);
    ref << 2.0, 0.0;
    mpc::HostMpc::Result r;
    const auto t0 = Clock::now();
    if (!controller->step(dxs, ys, ref, r).ok()) return false;
    stepUs.push_back(1000.0 * msSince(t0));
    // The same QP through core/mpc's Hildreth, cold, for the full dU.
    const auto t1 = Clock::now();
    const Eigen::VectorXd dd = gamma + M * (Einv * f);
    Eigen::VectorXd lambda = Eigen::VectorXd::Zero(M.rows());
    mpc::hildreth(P, dd, lambda, 200, 1e-12);
    const Eigen::VectorXd dU = -Einv * (f + M.transpose() * lambda);
    qpUs.push_back(1000.0 * msSince(t1));
    const double unconstrained = (-Einv * f)[0];
    if (r.status == mpc::SolveStatus::kUnconstrainedOptimal) {
      worstUnconstrained = std::max(worstUnconstrained, std::abs(unconstrained - r.du[0]));
    } else {
      ++constrainedSteps;
    }
    worstHildreth = std::max(worstHildreth, std::abs(dU[0] - r.du[0]));
    rows.row(k) << f.transpose(), gamma.transpose(), r.du[0], r.iterations, stepUs.back(),
        r.activeConstraints, dU.transpose();
    uPrev = r.u[0];
    xPrev = x;
    x = d.A * x + d.B * r.u;
  }
  writeMatrix(out + "/" + qc.name + "_E.csv", E);
  writeMatrix(out + "/" + qc.name + "_M.csv", M);
  writeMatrix(out + "/" + qc.name + "_qp.csv", rows);
  std::sort(stepUs.begin(), stepUs.end());
  std::sort(qpUs.begin(), qpUs.end());
  std::printf(
      "ours   qp %-12s duty +-%g %%, rate +-%g %%/sample: %d steps, %d constrained; "
      "controller step median %.2f us (max %.2f); Hildreth alone median %.2f us; "
      "final position %.4f m\n",
      qc.name, qc.uLimit, qc.duLimit, steps, constrainedSteps, stepUs[stepUs.size() / 2],
      stepUs.back(), qpUs[qpUs.size() / 2], (d.C * x)[0]);
  std::printf(
      "check  qp %-12s unconstrained first move vs controller: max |diff| %.2e; "
      "Hildreth dU(1) vs controller: %.2e\n",
      qc.name, worstUnconstrained, worstHildreth);
  return worstUnconstrained < 1e-9 && worstHildreth < 1e-6;
}

}  // namespace

int main(int argc, char** argv) {
  QCoreApplication app(argc, argv);
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s REPLICATION_DIR OUT_DIR\n", argv[0]);
    return 2;
  }
  const QString dir = QString::fromLocal8Bit(argv[1]);
  const std::string out = argv[2];
  bool ok = identification(dir, out);
  ok = qps(dir, out, {"table1", 100.0, 100.0}) && ok;
  ok = qps(dir, out, {"constrained", 30.0, 3.0}) && ok;
  return ok ? 0 : 1;
}

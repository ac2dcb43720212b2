#include "core/ident/friction.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "core/ident/preprocess.hpp"
#include "core/model/analysis.hpp"

namespace motorlab::ident {

namespace {

using estimate::FrictionEstimator;
using Simulator = FrictionEstimator<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic>;

// The input-side friction's own dynamics: the position integrator and one mechanical pole.
constexpr int kPhysicsOrder = 2;

std::string fixed(double value, int digits) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", digits, value);
  return text;
}

// Mean speed over the period each sample's input drives: the next speed sample (a speed output
// is a count difference over the period before it), or the position's change to the next one.
Eigen::VectorXd periodSpeed(const Eigen::MatrixXd& y, double ts) {
  const Eigen::Index n = y.cols();
  Eigen::VectorXd v(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Index next = std::min(k + 1, n - 1);
    v[k] = y.rows() > 1 ? y(1, next) : (k + 1 < n ? (y(0, k + 1) - y(0, k)) / ts : 0.0);
  }
  return v;
}

Eigen::VectorXd periodSpeed(const Dataset& d) {
  return periodSpeed(d.y, d.ts);
}

double restSpeed(const Eigen::VectorXd& v, const FrictionFitOptions& options) {
  if (options.rest_speed > 0) return options.rest_speed;
  return 0.01 * std::sqrt(v.squaredNorm() / std::max<double>(1, static_cast<double>(v.size())));
}

Error lowpass(Eigen::MatrixXd& rows, const Sos& sos) {
  for (Eigen::Index r = 0; r < rows.rows(); ++r) {
    auto f = sosfiltfilt(sos, rows.row(r).transpose());
    if (!f.ok()) return f.error();
    rows.row(r) = f.value().transpose();
  }
  return {};
}

// Output of a discrete model from x0 = 0 on one input sequence (ny x N).
Eigen::MatrixXd response(const model::StateSpaceXd& m, const Eigen::RowVectorXd& u) {
  Eigen::MatrixXd y;
  if (!model::simulate(m, u, Eigen::VectorXd::Zero(m.nx()), y).ok()) return {};
  return y;
}

struct Levels {
  double gain = 1, positive = 0, negative = 0;
};

// With the model's dynamics fixed, the output is linear in its input gain g, the two levels
// and the initial state: y = g G[d m] − g levelPositive G[s+] − g levelNegative G[s−] + O x0
// (all on the filtered signals). The gain is free because a linear fit without friction has
// absorbed it as a smaller gain: fixing it would keep the levels near 0.
Levels fitLevels(const model::StateSpaceXd& g, const Eigen::MatrixXd& y,
                 const Eigen::RowVectorXd& driven, const Eigen::RowVectorXd& forward,
                 const Eigen::RowVectorXd& backward) {
  const Eigen::Index n = y.cols();
  const int ny = static_cast<int>(y.rows());
  const int nx = g.nx();
  const Eigen::MatrixXd yd = response(g, driven);
  const Eigen::MatrixXd yp = response(g, forward);
  const Eigen::MatrixXd yn = response(g, backward);
  if (yd.size() == 0 || yp.size() == 0 || yn.size() == 0) return {};
  // Free responses C A^k e_j.
  std::vector<Eigen::MatrixXd> free(static_cast<std::size_t>(nx));
  const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(1, n);
  for (int j = 0; j < nx; ++j) {
    if (!model::simulate(g, zero, Eigen::VectorXd::Unit(nx, j), free[static_cast<std::size_t>(j)])
             .ok())
      return {};
  }
  Eigen::MatrixXd a(n * ny, 3 + nx);
  Eigen::VectorXd b(n * ny);
  for (int o = 0; o < ny; ++o) {
    const double sd = std::sqrt((y.row(o).array() - y.row(o).mean()).square().mean());
    const double w = sd > 0 ? 1.0 / sd : 1.0;
    const auto rows = Eigen::seqN(o * n, n);
    a(rows, 0) = w * yd.row(o).transpose();
    a(rows, 1) = -w * yp.row(o).transpose();
    a(rows, 2) = -w * yn.row(o).transpose();
    for (int j = 0; j < nx; ++j)
      a(rows, 3 + j) = w * free[static_cast<std::size_t>(j)].row(o).transpose();
    b(rows) = w * y.row(o).transpose();
  }
  const Eigen::VectorXd theta = a.colPivHouseholderQr().solve(b);
  if (!theta.allFinite() || !(theta[0] > 0)) return {};
  return {theta[0], theta[1] / theta[0], theta[2] / theta[0]};
}

// The steady-state friction map: at every hold of the input long enough for the speed to
// settle, u = a v + levelPositive [v > 0] + levelNegative [v < 0] (the steady state of the
// input-side model), by least squares over the holds. A hold counts when it lasts at least 30
// samples and the speeds over the two quarters of its second half agree within 1 % (plus a
// tenth of the rest speed); its speed is the position's change over that second half (a count
// difference over many periods: the encoder's quantisation shrinks with the length). False when
// the data hold too few levels in either direction.
bool steadyStateLevels(const Dataset& d, double rest, const FrictionModel& f, Levels& levels,
                       int* points) {
  std::vector<double> duty, v;
  const Eigen::Index n = d.size();
  const auto speedOver = [&](Eigen::Index from, Eigen::Index to) {  // positions at from, to
    return (d.y(0, to) - d.y(0, from)) / (static_cast<double>(to - from) * d.ts);
  };
  Eigen::Index start = 0;
  for (Eigen::Index k = 1; k <= n; ++k) {
    if (k < n && d.u(0, k) == d.u(0, start)) continue;
    // Periods start .. k - 1 hold the input; positions start .. k bound them.
    const Eigen::Index end = std::min(k, n - 1);
    const Eigen::Index half = (end - start) / 2;
    if (end - start >= 30) {
      const Eigen::Index from = end - half, mid = end - half / 2;
      const double settled = speedOver(from, end);
      const double early = speedOver(from, mid), late = speedOver(mid, end);
      if (std::fabs(late - early) <= 0.01 * std::fabs(settled) + 0.1 * rest &&
          std::fabs(settled) > rest) {
        duty.push_back(f.drive(d.u(0, start)));
        v.push_back(settled);
      }
    }
    start = k;
  }
  const auto m = static_cast<Eigen::Index>(duty.size());
  Eigen::MatrixXd a(m, 3);
  Eigen::VectorXd b(m);
  int forward = 0, backward = 0;
  for (Eigen::Index r = 0; r < m; ++r) {
    const double vr = v[static_cast<std::size_t>(r)];
    a(r, 0) = vr;
    a(r, 1) = vr > 0 ? 1.0 : 0.0;
    a(r, 2) = vr < 0 ? 1.0 : 0.0;
    b[r] = duty[static_cast<std::size_t>(r)];
    (vr > 0 ? forward : backward) += 1;
  }
  if (points != nullptr) *points = static_cast<int>(m);
  if (forward < 2 || backward < 2 || m < 5) return false;
  const Eigen::VectorXd theta = a.colPivHouseholderQr().solve(b);
  if (!theta.allFinite() || !(theta[0] > 0)) return false;
  levels = {1.0, theta[1], theta[2]};
  return true;
}

Eigen::VectorXd effectiveInput(const Eigen::MatrixXd& u, const Eigen::VectorXd& v, double rest,
                               const FrictionModel& f, Eigen::VectorXd* moving_sign) {
  Eigen::VectorXd ueff(u.cols());
  if (moving_sign != nullptr) moving_sign->resize(u.cols());
  for (Eigen::Index k = 0; k < u.cols(); ++k) {
    const int s = v[k] > rest ? 1 : (v[k] < -rest ? -1 : 0);
    ueff[k] = s == 0 ? 0.0 : f.drive(u(0, k)) - f.level(s);
    if (moving_sign != nullptr) (*moving_sign)[k] = s;
  }
  return ueff;
}

// The friction-aware model simulated from x0 with its own stick logic (yhat ny x N); false if it
// diverged.
bool simulateFrom(Simulator& sim, const Eigen::VectorXd& x0, const Eigen::MatrixXd& u, double range,
                  Eigen::MatrixXd& yhat) {
  if (!sim.start(x0).ok()) return false;
  yhat.resize(sim.model().ny(), u.cols());
  Simulator::InputVector uk(1);
  for (Eigen::Index k = 0; k < u.cols(); ++k) {
    yhat.col(k) = sim.output();
    if (!yhat.col(k).allFinite() || yhat.col(k).cwiseAbs().maxCoeff() > 1e6 * range) return false;
    uk[0] = u(0, k);
    if (!sim.propagate(uk).ok()) return false;
  }
  return true;
}

// The joint refinement's model: the linear part in a basis whose first state is the position
// integrator (A's first column e1, held there), the two levels and the initial state.
struct Joint {
  Eigen::MatrixXd a, b, c;
  double positive = 0, negative = 0;
  Eigen::VectorXd x0;
};

Eigen::VectorXd pack(const Joint& j) {
  const Eigen::Index n = j.a.rows(), l = j.c.rows();
  Eigen::VectorXd t(n * (n - 1) + n + l * n + 2 + n);
  t << j.a.rightCols(n - 1).reshaped(), j.b.reshaped(), j.c.reshaped(), j.positive, j.negative,
      j.x0;
  return t;
}

Joint unpack(const Eigen::VectorXd& t, Eigen::Index n, Eigen::Index l) {
  Joint j;
  j.a = Eigen::MatrixXd::Zero(n, n);
  j.a(0, 0) = 1.0;
  Eigen::Index at = 0;
  const auto take = [&](Eigen::Index count) {
    const Eigen::VectorXd part = t.segment(at, count);
    at += count;
    return part;
  };
  j.a.rightCols(n - 1) = take(n * (n - 1)).reshaped(n, n - 1);
  j.b = take(n).reshaped(n, 1);
  j.c = take(l * n).reshaped(l, n);
  j.positive = t[at++];
  j.negative = t[at++];
  j.x0 = take(n);
  return j;
}

// Weighted simulation residual (outputs scaled to unit spread) of the model whose friction is
// smooth: u_eff = dz(u) − levelPositive σ − levelNegative (1 − σ), σ = (1 + tanh(v/ε))/2 with v
// the model's own speed (the speed output, or the position's free change over the period).
// Empty when the simulation leaves 1e6 times the data's range.
Eigen::VectorXd smoothResidual(const Joint& j, const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                               const Eigen::VectorXd& weight, const FrictionModel& f, double ts,
                               double eps, double range) {
  const Eigen::Index n = j.a.rows(), l = j.c.rows(), N = u.cols();
  Eigen::VectorXd r(l * N), x = j.x0, next(n), yk(l);
  for (Eigen::Index k = 0; k < N; ++k) {
    yk.noalias() = j.c * x;
    if (!yk.allFinite() || yk.cwiseAbs().maxCoeff() > 1e6 * range) return {};
    r.segment(k * l, l) = weight.cwiseProduct(y.col(k) - yk);
    next.noalias() = j.a * x;
    const double v = l > 1 ? yk[1] : (j.c.row(0).dot(next) - yk[0]) / ts;
    const double sigma = 0.5 * (1.0 + std::tanh(v / eps));
    const double drive = f.drive(u(0, k)) - j.positive * sigma - j.negative * (1.0 - sigma);
    next.noalias() += j.b * drive;
    x.swap(next);
  }
  return r;
}

// The friction-aware model's fit on its data with its own stick logic, from its best initial
// state: the mean over the outputs [%] (-inf when it diverges).
double stickFit(const model::StateSpaceXd& m, const FrictionModel& f, const Dataset& d) {
  auto c = simulateWithFriction(m, f, d.u, d.y, true);
  if (!c.ok() || c->diverged) return -std::numeric_limits<double>::infinity();
  return c->fit.mean();
}

// The largest |z| of the linear part's poles but the one nearest z = 1 (the position
// integrator); 0 for a first-order model.
double driftingPole(const model::StateSpaceXd& m) {
  const Eigen::VectorXcd z = Eigen::EigenSolver<Eigen::MatrixXd>(m.A).eigenvalues();
  Eigen::Index integrator = 0;
  for (Eigen::Index i = 1; i < z.size(); ++i)
    if (std::abs(z[i] - 1.0) < std::abs(z[integrator] - 1.0)) integrator = i;
  double largest = 0;
  for (Eigen::Index i = 0; i < z.size(); ++i)
    if (i != integrator) largest = std::max(largest, std::abs(z[i]));
  return largest;
}

// Step 4 of friction.hpp: the levels and the linear part together by Levenberg-Marquardt on the
// simulation error with the smooth friction, ε from 0.3 to 0.01 of the RMS speed (each ε's
// optimum starts the next), the position integrator held at z = 1. Every ε's model whose other
// poles stay inside the unit circle is scored with the exact stick logic on the same data; `m`
// and `f` become the best of those and the start. False when the start has no real pole near
// z = 1 to hold (nothing changes).
bool refineJointly(const Dataset& d, const FrictionFitOptions& options, model::StateSpaceXd& m,
                   FrictionModel& f) {
  const Eigen::Index n = m.nx(), l = m.ny(), N = d.size();
  if (n < 2) return false;
  Eigen::EigenSolver<Eigen::MatrixXd> es(m.A);
  Eigen::Index pole = 0;
  for (Eigen::Index i = 1; i < n; ++i) {
    if (std::abs(es.eigenvalues()[i] - 1.0) < std::abs(es.eigenvalues()[pole] - 1.0)) pole = i;
  }
  if (std::abs(es.eigenvalues()[pole].imag()) > 1e-9 ||
      std::abs(es.eigenvalues()[pole] - 1.0) > 1e-2)
    return false;
  Eigen::VectorXd w = es.eigenvectors().col(pole).real();
  w.normalize();
  const Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(w).householderQ();
  Joint j;
  j.a = q.transpose() * m.A * q;
  j.a.col(0).setZero();
  j.a(0, 0) = 1.0;
  j.b = q.transpose() * m.B;
  j.c = m.C * q;
  j.positive = f.levelPositive;
  j.negative = f.levelNegative;
  double best = -std::numeric_limits<double>::infinity();
  j.x0 = Eigen::VectorXd::Zero(n);
  if (auto c = simulateWithFriction(m, f, d.u, d.y, true); c.ok()) {
    j.x0 = q.transpose() * c->x0;
    if (!c->diverged) best = c->fit.mean();
  }
  Eigen::VectorXd weight(l);
  for (Eigen::Index o = 0; o < l; ++o) {
    const double sd = std::sqrt((d.y.row(o).array() - d.y.row(o).mean()).square().mean());
    weight[o] = sd > 0 ? 1.0 / sd : 1.0;
  }
  const double range = std::max(1.0, d.y.cwiseAbs().maxCoeff());
  const Eigen::VectorXd speed = periodSpeed(d);
  const double speedRms = std::sqrt(speed.squaredNorm() / static_cast<double>(N));
  if (!(speedRms > 0)) return false;

  Eigen::VectorXd theta = pack(j);
  for (double kappa : {0.3, 0.1, 0.03, 0.01}) {
    const double eps = kappa * speedRms;
    const auto residual = [&](const Eigen::VectorXd& t) {
      return smoothResidual(unpack(t, n, l), d.u, d.y, weight, f, d.ts, eps, range);
    };
    Eigen::VectorXd r = residual(theta);
    if (r.size() == 0) break;
    double cost = r.squaredNorm(), lambda = 1e-3;
    for (int it = 0; it < options.joint_iterations; ++it) {
      Eigen::MatrixXd jac(r.size(), theta.size());
      bool finite = true;
      for (Eigen::Index p = 0; p < theta.size() && finite; ++p) {
        Eigen::VectorXd t = theta;
        const double h = 1e-6 * std::max(1.0, std::fabs(theta[p]));
        t[p] += h;
        const Eigen::VectorXd rp = residual(t);
        finite = rp.size() == r.size();
        if (finite) jac.col(p) = (rp - r) / h;
      }
      if (!finite) break;
      const Eigen::MatrixXd jtj = jac.transpose() * jac;
      const Eigen::VectorXd jtr = jac.transpose() * r;
      bool improved = false, small = false;
      for (int tries = 0; tries < 10 && !improved; ++tries) {
        Eigen::MatrixXd damped = jtj;
        damped.diagonal() +=
            lambda * jtj.diagonal() +
            Eigen::VectorXd::Constant(theta.size(), 1e-12 * jtj.diagonal().maxCoeff());
        const Eigen::VectorXd t = theta - damped.ldlt().solve(jtr);
        const Eigen::VectorXd rt = t.allFinite() ? residual(t) : Eigen::VectorXd();
        if (rt.size() == r.size() && rt.squaredNorm() < cost) {
          small = cost - rt.squaredNorm() < 1e-4 * cost;
          theta = t;
          r = rt;
          cost = r.squaredNorm();
          lambda = std::max(1e-9, lambda / 5);
          improved = true;
        } else {
          lambda *= 10;
        }
      }
      if (!improved || small) break;
    }
    const Joint at = unpack(theta, n, l);
    if (at.negative > at.positive) continue;
    model::StateSpaceXd candidate = m;
    candidate.A = at.a;
    candidate.B = at.b;
    candidate.C = at.c;
    FrictionModel levels = f;
    levels.levelPositive = at.positive;
    levels.levelNegative = at.negative;
    const double score = stickFit(candidate, levels, d);
    if (driftingPole(candidate) >= 1.0) continue;
    if (score > best) {
      best = score;
      m = candidate;
      f = levels;
    }
  }
  return true;
}

// Steps 2..4 of friction.hpp at the order options.identify.order, from the given levels (the
// steady-state map's, the cascade's lower order's, or 0), on validated data and options.
Expected<FrictionFit> fitAtOrder(const Dataset& data, const FrictionFitOptions& options,
                                 const Sos& sos, FrictionModel friction, bool steady_state,
                                 int steady_points) {
  const bool smooth = options.lowpass_hz > 0;
  FrictionFit out;
  out.steady_state = steady_state;
  out.steady_points = steady_points;
  Eigen::VectorXd sign;
  Dataset work = data;
  work.u.row(0) = effectiveInput(data, friction, options, &sign).transpose();
  if (smooth) {
    if (Error e = lowpass(work.u, sos); e.code != ErrorCode::kOk) return e;
    if (Error e = lowpass(work.y, sos); e.code != ErrorCode::kOk) return e;
  }
  // The regressors of the levels, filtered as the data are.
  Eigen::MatrixXd regressors(3, data.size());
  for (Eigen::Index k = 0; k < data.size(); ++k) {
    regressors(0, k) = sign[k] != 0 ? friction.drive(data.u(0, k)) : 0.0;
    regressors(1, k) = sign[k] > 0 ? 1.0 : 0.0;
    regressors(2, k) = sign[k] < 0 ? 1.0 : 0.0;
  }
  if (smooth) {
    if (Error e = lowpass(regressors, sos); e.code != ErrorCode::kOk) return e;
  }

  Dataset linearData = work;
  if (options.linear_samples > 0 && options.linear_samples < work.size()) {
    auto head = trim(work, 0, options.linear_samples);
    if (!head.ok()) return makeError(head.error().code, "friction fit: " + head.error().message);
    linearData = head.value();
  }
  auto first = identify(linearData, options.identify);
  if (!first.ok())
    return makeError(first.error().code,
                     "friction fit, first linear fit: " + first.error().message);
  out.first = first.value();
  out.discrete = out.first.discrete();
  if (out.first.pem.continuous.nx() > 0) {
    out.continuous = out.first.pem.continuous;
  } else if (const Status s = model::d2cZoh(out.discrete, out.continuous); !s.ok()) {
    return makeError(s.code, std::string("friction fit: ") + s.message);
  }

  for (int it = 0; it < options.iterations; ++it) {
    const Levels levels =
        fitLevels(out.discrete, work.y, regressors.row(0), regressors.row(1), regressors.row(2));
    friction.levelPositive = levels.positive;
    friction.levelNegative = levels.negative;
    if (friction.levelNegative > friction.levelPositive) {
      // Not a friction the data support: one level for both directions.
      friction.levelPositive = friction.levelNegative = 0.5 * (levels.positive + levels.negative);
    }
    work.u = (regressors.row(0) - friction.levelPositive * regressors.row(1) -
              friction.levelNegative * regressors.row(2));
    // The gain found with the levels, as the refinement's start.
    out.continuous.B *= levels.gain;
    PemOptions pem = options.identify.pem;
    auto refined = pemRefine(out.continuous, work.u, work.y, data.ts, pem);
    if (!refined.ok())
      return makeError(refined.error().code,
                       "friction fit, refinement: " + refined.error().message);
    out.continuous = refined.value().continuous;
    out.discrete = refined.value().discrete;
    out.iterations = it + 1;
  }
  // The steady-state map measured the levels where the data settle; step 4 is for data that
  // never do (closed-loop records).
  if (options.joint && !out.steady_state) {
    model::StateSpaceXd joint = out.discrete;
    FrictionModel levels = friction;
    model::StateSpaceXd continuous;
    // Kept only with a continuous equivalent (no z-pole on the negative real axis).
    if (refineJointly(data, options, joint, levels) && model::d2cZoh(joint, continuous).ok()) {
      out.discrete = joint;
      out.continuous = continuous;
      friction = levels;
    }
  }
  out.friction = friction;
  auto c = simulateWithFriction(out.discrete, friction, data.u, data.y, false);
  if (!c.ok()) return makeError(c.error().code, "friction fit: " + c.error().message);
  out.fit = c.value().fit;
  return out;
}

// Step 4 from the linear model of the asked order on the raw input less its mean, that mean
// both levels (a friction-free start that replays the linear fit while the axis moves).
Expected<FrictionFit> fitFromLinear(const Dataset& data, const FrictionFitOptions& options,
                                    FrictionModel friction) {
  Dataset centred = data;
  const double mean = data.u.mean();
  centred.u.array() -= mean;
  auto first = identify(centred, options.identify);
  if (!first.ok())
    return makeError(first.error().code, "friction fit, linear start: " + first.error().message);
  FrictionFit out;
  out.first = first.value();
  out.discrete = out.first.discrete();
  const double offset = out.first.input_offset.size() > 0 ? out.first.input_offset[0] : 0.0;
  friction.levelPositive = friction.levelNegative = mean + offset;
  if (!refineJointly(data, options, out.discrete, friction))
    return makeError(ErrorCode::kNoConvergence,
                     "friction fit, linear start: no position integrator to hold");
  if (const Status s = model::d2cZoh(out.discrete, out.continuous); !s.ok())
    return makeError(s.code, std::string("friction fit, linear start: ") + s.message);
  out.friction = friction;
  auto c = simulateWithFriction(out.discrete, friction, data.u, data.y, false);
  if (!c.ok()) return makeError(c.error().code, "friction fit: " + c.error().message);
  out.fit = c.value().fit;
  return out;
}

}  // namespace

Eigen::VectorXd effectiveInput(const Dataset& d, const FrictionModel& f,
                               const FrictionFitOptions& options, Eigen::VectorXd* moving_sign) {
  const Eigen::VectorXd v = periodSpeed(d);
  return effectiveInput(d.u, v, restSpeed(v, options), f, moving_sign);
}

Expected<FrictionFit> identifyWithFriction(const Dataset& data, const FrictionFitOptions& options) {
  if (const Error e = validateDataset(data); e.code != ErrorCode::kOk) return e;
  if (data.nu() != 1)
    return makeError(ErrorCode::kDimensionMismatch,
                     "friction fit: the data need exactly one input (the duty), got " +
                         std::to_string(data.nu()));
  if (!(options.dead_band >= 0) || !std::isfinite(options.dead_band))
    return makeError(ErrorCode::kInvalidArgument,
                     "friction fit: dead_band must be finite and >= 0");
  if (options.iterations < 0 || options.iterations > 50)
    return makeError(ErrorCode::kInvalidArgument, "friction fit: iterations must be within 0..50");
  if (options.joint_iterations < 0 || options.joint_iterations > 200)
    return makeError(ErrorCode::kInvalidArgument,
                     "friction fit: joint_iterations must be within 0..200");
  if (options.lowpass_hz < 0 || !std::isfinite(options.lowpass_hz))
    return makeError(ErrorCode::kInvalidArgument,
                     "friction fit: lowpass_hz must be finite and >= 0");
  if (options.linear_samples < 0)
    return makeError(ErrorCode::kInvalidArgument, "friction fit: linear_samples must be >= 0");

  Sos sos;
  if (options.lowpass_hz > 0) {
    const double wn = options.lowpass_hz / (0.5 / data.ts);
    auto s = butterworthSos(options.lowpass_order, wn);
    if (!s.ok())
      return makeError(ErrorCode::kInvalidArgument,
                       "friction fit: lowpass_hz: " + s.error().message);
    sos = s.value();
  }

  FrictionModel friction;
  friction.deadBand = options.dead_band;
  const Eigen::VectorXd speed = periodSpeed(data);
  Levels mapped;
  int steady_points = 0;
  const bool steady =
      steadyStateLevels(data, restSpeed(speed, options), friction, mapped, &steady_points);
  if (steady) {
    friction.levelPositive = mapped.positive;
    friction.levelNegative = std::min(mapped.negative, mapped.positive);
  }
  const int order = options.identify.order;
  if (steady || (order > 0 && order <= kPhysicsOrder))
    return fitAtOrder(data, options, sos, friction, steady, steady_points);

  // The cascade (friction.hpp step 5): the physics' order first; the asked order from its
  // levels and from 0 (step 2's own start); the best stick-logic replay of the data among the
  // candidates whose linear part does not drift.
  FrictionFitOptions physics = options;
  physics.identify.order = kPhysicsOrder;
  auto best = fitAtOrder(data, physics, sos, friction, false, steady_points);
  if (!best.ok()) return fitAtOrder(data, options, sos, friction, false, steady_points);
  const double physicsFit = stickFit(best->discrete, best->friction, data);
  double bestFit = physicsFit;
  const std::string physicsName = "order " + std::to_string(kPhysicsOrder);
  const std::string named = order > 0 ? "order " + std::to_string(order) : "the selected order";
  std::vector<std::string> notes;
  FrictionModel seeded = friction;
  seeded.levelPositive = best->friction.levelPositive;
  seeded.levelNegative = best->friction.levelNegative;
  std::string kept = physicsName + "'s fit kept";
  struct Start {
    FrictionModel levels;
    std::string from;
    bool linear;
  };
  for (const Start& start :
       {Start{seeded, std::string(" from ") + physicsName + "'s levels", false},
        Start{friction, std::string(" from levels 0"), false},
        Start{friction, std::string(" from its linear fit"), true}}) {
    const std::string& from = start.from;
    auto asked = start.linear ? fitFromLinear(data, options, start.levels)
                              : fitAtOrder(data, options, sos, start.levels, false, steady_points);
    if (!asked.ok()) {
      notes.push_back(named + from + " failed: " + asked.error().message);
      continue;
    }
    if (const double drift = driftingPole(asked->discrete); drift >= 1.0) {
      notes.push_back(named + from + " has a pole at |z| = " + fixed(drift, 5) +
                      " besides the integrator (a drift, not a friction-free axis)");
      continue;
    }
    const double askedFit = stickFit(asked->discrete, asked->friction, data);
    notes.push_back(named + from + " replays the data with its stick logic at " +
                    fixed(askedFit, 2) + " % (" + physicsName + ": " + fixed(physicsFit, 2) +
                    " %)");
    if (askedFit > bestFit) {
      bestFit = askedFit;
      best = std::move(asked);
      kept = named + from + " kept" +
             (start.linear ? " (at this order the data favour no friction beyond the input's "
                             "mean, one level for both directions)"
                           : "");
    }
  }
  notes.push_back(kept);
  best->notes = notes;
  return best;
}

Expected<Comparison> simulateWithFriction(const model::StateSpaceXd& discrete,
                                          const FrictionModel& friction, const Eigen::MatrixXd& u,
                                          const Eigen::MatrixXd& y, bool estimate_x0) {
  if (u.rows() != 1 || y.cols() != u.cols() || y.rows() != discrete.ny() || u.cols() < 2) {
    return makeError(ErrorCode::kDimensionMismatch,
                     "friction simulation: u must be 1 x N and y ny x N, N >= 2");
  }
  Simulator sim;
  if (const Status s = sim.setup(discrete, friction); !s.ok()) return makeError(s.code, s.message);
  const double range = std::max(1.0, y.cwiseAbs().maxCoeff());
  Comparison c;
  Eigen::VectorXd x0 = sim.restDirection() * y(0, 0);
  if (estimate_x0) {
    // Start: the linear part's least-squares x0 for the input the measured motion implies.
    const Eigen::VectorXd v = periodSpeed(y, discrete.ts);
    FrictionFitOptions defaults;
    const Eigen::VectorXd ueff = effectiveInput(u, v, restSpeed(v, defaults), friction, nullptr);
    if (auto guess = estimateInitialState(discrete, ueff.transpose(), y); guess.ok())
      x0 = guess.value();
    // Then Gauss-Newton with Levenberg damping on the simulation error itself.
    Eigen::MatrixXd yhat;
    const auto cost = [&](const Eigen::VectorXd& x) {
      return simulateFrom(sim, x, u, range, yhat) ? (y - yhat).squaredNorm()
                                                  : std::numeric_limits<double>::infinity();
    };
    double best = cost(x0);
    if (!std::isfinite(best)) {
      x0 = sim.restDirection() * y(0, 0);
      best = cost(x0);
    }
    const int n = discrete.nx();
    double lambda = 1e-3;
    bool settled = !std::isfinite(best);
    for (int it = 0; it < 20 && !settled; ++it) {
      Eigen::MatrixXd base;
      simulateFrom(sim, x0, u, range, base);
      const Eigen::MatrixXd residual = y - base;
      const Eigen::VectorXd r = Eigen::Map<const Eigen::VectorXd>(residual.data(), residual.size());
      Eigen::MatrixXd jac(y.size(), n);
      for (int j = 0; j < n; ++j) {
        Eigen::VectorXd x = x0;
        const double h = 1e-6 * std::max(1.0, std::fabs(x0[j]));
        x[j] += h;
        if (!simulateFrom(sim, x, u, range, yhat))
          return makeError(ErrorCode::kNoConvergence,
                           "friction simulation: the model diverged near the initial state");
        const Eigen::MatrixXd change = (yhat - base) / h;
        jac.col(j) = Eigen::Map<const Eigen::VectorXd>(change.data(), change.size());
      }
      const Eigen::MatrixXd jtj = jac.transpose() * jac;
      const Eigen::VectorXd jtr = jac.transpose() * r;
      bool improved = false;
      for (int tries = 0; tries < 8 && !improved; ++tries) {
        Eigen::MatrixXd damped = jtj;
        damped.diagonal() *= 1.0 + lambda;
        const Eigen::VectorXd candidate = x0 + damped.ldlt().solve(jtr);
        const double value = cost(candidate);
        if (value < best) {
          settled = (best - value) <= 1e-9 * best;
          x0 = candidate;
          best = value;
          lambda = std::max(1e-9, lambda * 0.3);
          improved = true;
        } else {
          lambda *= 10;
        }
      }
      settled = settled || !improved;
    }
  }
  c.x0 = x0;
  if (!simulateFrom(sim, x0, u, range, c.yhat)) {
    c.diverged = true;
    c.fit = Eigen::VectorXd::Constant(y.rows(), -std::numeric_limits<double>::infinity());
    c.rmse = Eigen::VectorXd::Constant(y.rows(), std::numeric_limits<double>::infinity());
    return c;
  }
  c.fit = fitPercent(y, c.yhat);
  c.rmse = rmse(y, c.yhat);
  return c;
}

}  // namespace motorlab::ident

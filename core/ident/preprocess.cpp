#include "core/ident/preprocess.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <numbers>

namespace motorlab::ident {
namespace {

using Cplx = std::complex<double>;

struct Zpk {
  std::vector<Cplx> z;
  std::vector<Cplx> p;
  double k = 1.0;
};

Error checkLowpass(int order, double wn) {
  if (order < 1 || order > 20)
    return makeError(ErrorCode::kInvalidArgument,
                     "filter: order " + std::to_string(order) + " outside 1..20");
  if (!(wn > 0.0 && wn < 1.0))
    return makeError(ErrorCode::kInvalidArgument,
                     "filter: cut-off " + std::to_string(wn) + " must be inside (0, 1) of Nyquist");
  return {};
}

// Analog prototype -> digital low-pass, as scipy's iirfilter: lp2lp_zpk then bilinear_zpk (fs=2).
Zpk digitalLowpass(Zpk analog, double wn) {
  const double fs2 = 4.0;
  const double warped = 4.0 * std::tan(std::numbers::pi * wn / 2.0);
  const int degree = static_cast<int>(analog.p.size() - analog.z.size());
  for (auto& p : analog.p) p *= warped;
  for (auto& z : analog.z) z *= warped;
  analog.k *= std::pow(warped, degree);
  Zpk d;
  Cplx num = 1.0;
  Cplx den = 1.0;
  for (const auto& z : analog.z) {
    d.z.push_back((fs2 + z) / (fs2 - z));
    num *= fs2 - z;
  }
  for (const auto& p : analog.p) {
    d.p.push_back((fs2 + p) / (fs2 - p));
    den *= fs2 - p;
  }
  for (int i = 0; i < degree; ++i) d.z.push_back(-1.0);
  d.k = analog.k * (num / den).real();
  return d;
}

Zpk buttap(int n) {
  Zpk a;
  for (int m = -n + 1; m < n; m += 2)
    a.p.push_back(-std::exp(Cplx(0.0, std::numbers::pi * m / (2.0 * n))));
  a.k = 1.0;
  return a;
}

Zpk cheb1ap(int n, double rp) {
  Zpk a;
  const double eps = std::sqrt(std::pow(10.0, 0.1 * rp) - 1.0);
  const double mu = std::asinh(1.0 / eps) / n;
  Cplx prod = 1.0;
  for (int m = -n + 1; m < n; m += 2) {
    const double theta = std::numbers::pi * m / (2.0 * n);
    a.p.push_back(-std::sinh(Cplx(mu, theta)));
    prod *= -a.p.back();
  }
  a.k = prod.real();
  if (n % 2 == 0) a.k /= std::sqrt(1.0 + eps * eps);
  return a;
}

Eigen::VectorXd polyReal(const std::vector<Cplx>& roots) {
  std::vector<Cplx> c{1.0};
  for (const auto& r : roots) {
    c.push_back(0.0);
    for (size_t i = c.size() - 1; i > 0; --i) c[i] -= r * c[i - 1];
  }
  Eigen::VectorXd out(static_cast<Eigen::Index>(c.size()));
  for (size_t i = 0; i < c.size(); ++i) out[static_cast<Eigen::Index>(i)] = c[i].real();
  return out;
}

// Low-pass zpk with all zeros at z = -1 -> sections: conjugate pole pairs, a real pole last.
Sos lowpassSos(const Zpk& d) {
  std::vector<Cplx> pairs;
  std::vector<double> reals;
  for (const auto& p : d.p) {
    if (std::abs(p.imag()) <= 1e-14)
      reals.push_back(p.real());
    else if (p.imag() > 0)
      pairs.push_back(p);
  }
  const Eigen::Index sections = static_cast<Eigen::Index>(pairs.size() + (reals.size() + 1) / 2);
  Sos sos(sections, 6);
  Eigen::Index s = 0;
  for (const auto& p : pairs) sos.row(s++) << 1, 2, 1, 1, -2 * p.real(), std::norm(p);
  for (size_t i = 0; i < reals.size(); i += 2) {
    if (i + 1 < reals.size())
      sos.row(s++) << 1, 2, 1, 1, -(reals[i] + reals[i + 1]), reals[i] * reals[i + 1];
    else
      sos.row(s++) << 1, 1, 0, 1, -reals[i], 0;
  }
  sos.block(0, 0, 1, 3) *= d.k;
  return sos;
}

// Steady-state state of a direct-form II transposed filter for a unit step (scipy lfilter_zi).
Eigen::VectorXd lfilterZi(const Eigen::VectorXd& b_in, const Eigen::VectorXd& a_in) {
  const Eigen::Index n = std::max(b_in.size(), a_in.size());
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(n);
  b.head(b_in.size()) = b_in / a_in[0];
  a.head(a_in.size()) = a_in / a_in[0];
  if (n == 1) return Eigen::VectorXd();
  Eigen::MatrixXd i_minus_a = Eigen::MatrixXd::Identity(n - 1, n - 1);
  // companion(a).T: first column -a[1:], superdiagonal ones.
  for (Eigen::Index r = 0; r < n - 1; ++r) i_minus_a(r, 0) += a[r + 1];
  for (Eigen::Index r = 0; r + 1 < n - 1; ++r) i_minus_a(r, r + 1) -= 1.0;
  const Eigen::VectorXd rhs = b.tail(n - 1) - a.tail(n - 1) * b[0];
  return i_minus_a.partialPivLu().solve(rhs);
}

// Direct-form II transposed, in place, from state z (length max(len a, len b) - 1).
void lfilterInPlace(const Eigen::VectorXd& b, const Eigen::VectorXd& a, Eigen::VectorXd& x,
                    Eigen::VectorXd z) {
  const Eigen::Index n = std::max(b.size(), a.size());
  Eigen::VectorXd bb = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd aa = Eigen::VectorXd::Zero(n);
  bb.head(b.size()) = b / a[0];
  aa.head(a.size()) = a / a[0];
  if (n == 3) {
    // A second-order section (every section of sosfiltfilt): the loop below with its state in
    // registers, the same operations in the same order (a third of the instructions).
    const double b0 = bb[0], b1 = bb[1], b2 = bb[2], a1 = aa[1], a2 = aa[2];
    double z0 = z[0], z1 = z[1];
    double* xs = x.data();
    for (Eigen::Index k = 0; k < x.size(); ++k) {
      const double xi = xs[k];
      const double yi = b0 * xi + z0;
      z0 = b1 * xi + z1 - a1 * yi;
      z1 = b2 * xi - a2 * yi;
      xs[k] = yi;
    }
    return;
  }
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    const double xi = x[k];
    const double yi = bb[0] * xi + (n > 1 ? z[0] : 0.0);
    for (Eigen::Index i = 0; i + 2 < n; ++i) z[i] = bb[i + 1] * xi + z[i + 1] - aa[i + 1] * yi;
    if (n > 1) z[n - 2] = bb[n - 1] * xi - aa[n - 1] * yi;
    x[k] = yi;
  }
}

// A signal of any stride (a row of a dataset's channels, without copying it).
using SignalRef = Eigen::Ref<const Eigen::VectorXd, 0, Eigen::InnerStride<>>;

// x with `edge` samples odd-mirrored at each end, into ext (resized).
Error oddExtend(const SignalRef& x, Eigen::Index edge, Eigen::VectorXd& ext) {
  const Eigen::Index n = x.size();
  if (n <= edge) {
    return makeError(ErrorCode::kInvalidArgument,
                     "filter: the signal has " + std::to_string(n) +
                         " samples, the zero-phase filter needs more than " + std::to_string(edge));
  }
  ext.resize(n + 2 * edge);
  for (Eigen::Index i = 0; i < edge; ++i) ext[i] = 2 * x[0] - x[edge - i];
  ext.segment(edge, n) = x;
  for (Eigen::Index i = 0; i < edge; ++i) ext[edge + n + i] = 2 * x[n - 1] - x[n - 2 - i];
  return {};
}

Error checkSignal(const Eigen::VectorXd& x) {
  if (!x.allFinite())
    return makeError(ErrorCode::kNotFinite, "filter: the signal has a NaN or inf sample");
  return {};
}

}  // namespace

Expected<TransferFunction> butterworth(int order, double wn) {
  if (Error e = checkLowpass(order, wn); e.code != ErrorCode::kOk) return e;
  const Zpk d = digitalLowpass(buttap(order), wn);
  TransferFunction tf;
  tf.b = d.k * polyReal(d.z);
  tf.a = polyReal(d.p);
  return tf;
}

Expected<Sos> butterworthSos(int order, double wn) {
  if (Error e = checkLowpass(order, wn); e.code != ErrorCode::kOk) return e;
  return lowpassSos(digitalLowpass(buttap(order), wn));
}

Expected<Sos> chebyshev1Sos(int order, double rp_db, double wn) {
  if (Error e = checkLowpass(order, wn); e.code != ErrorCode::kOk) return e;
  if (!(rp_db > 0.0))
    return makeError(ErrorCode::kInvalidArgument, "cheby1: ripple must be > 0 dB");
  return lowpassSos(digitalLowpass(cheb1ap(order, rp_db), wn));
}

Expected<Eigen::VectorXd> filtfilt(const TransferFunction& tf, const Eigen::VectorXd& x) {
  if (Error e = checkSignal(x); e.code != ErrorCode::kOk) return e;
  if (tf.a.size() < 1 || tf.b.size() < 1 || tf.a[0] == 0.0)
    return makeError(ErrorCode::kInvalidArgument, "filtfilt: a[0] must be non-zero");
  const Eigen::Index edge = 3 * std::max(tf.a.size(), tf.b.size());
  Eigen::VectorXd y;
  if (Error e = oddExtend(x, edge, y); e.code != ErrorCode::kOk) return e;
  const Eigen::VectorXd zi = lfilterZi(tf.b, tf.a);
  lfilterInPlace(tf.b, tf.a, y, zi * y[0]);
  y.reverseInPlace();
  lfilterInPlace(tf.b, tf.a, y, zi * y[0]);
  y.reverseInPlace();
  return Eigen::VectorXd(y.segment(edge, x.size()));
}

namespace {

// sosfiltfilt's passes over x odd-extended by `edge` samples at each end, in y (resized; the
// filtered signal is y.segment(edge, x.size())): the one buffer a caller that filters channel
// after channel keeps.
Error sosfiltfiltExtended(const Sos& sos, const SignalRef& x, Eigen::VectorXd& y,
                          Eigen::Index& edge) {
  if (!x.allFinite())
    return makeError(ErrorCode::kNotFinite, "filter: the signal has a NaN or inf sample");
  const Eigen::Index ns = sos.rows();
  if (ns < 1) return makeError(ErrorCode::kInvalidArgument, "sosfiltfilt: no sections");
  Eigen::Index zb2 = 0;
  Eigen::Index za2 = 0;
  for (Eigen::Index s = 0; s < ns; ++s) {
    zb2 += sos(s, 2) == 0.0;
    za2 += sos(s, 5) == 0.0;
  }
  edge = 3 * (2 * ns + 1 - std::min(zb2, za2));
  if (Error e = oddExtend(x, edge, y); e.code != ErrorCode::kOk) return e;
  std::vector<Eigen::VectorXd> zi(static_cast<size_t>(ns));
  double scale = 1.0;
  for (Eigen::Index s = 0; s < ns; ++s) {
    const Eigen::VectorXd b = sos.row(s).head(3).transpose();
    const Eigen::VectorXd a = sos.row(s).tail(3).transpose();
    zi[static_cast<size_t>(s)] = scale * lfilterZi(b, a);
    scale *= b.sum() / a.sum();
  }
  for (int pass = 0; pass < 2; ++pass) {
    const double y0 = y[0];
    for (Eigen::Index s = 0; s < ns; ++s) {
      lfilterInPlace(sos.row(s).head(3).transpose(), sos.row(s).tail(3).transpose(), y,
                     zi[static_cast<size_t>(s)] * y0);
    }
    y.reverseInPlace();
  }
  return {};
}

// decimate's anti-alias filter.
Expected<Sos> decimationFilter(int q) { return chebyshev1Sos(8, 0.05, 0.8 / q); }

}  // namespace

Expected<Eigen::VectorXd> sosfiltfilt(const Sos& sos, const Eigen::VectorXd& x) {
  Eigen::VectorXd y;
  Eigen::Index edge = 0;
  if (Error e = sosfiltfiltExtended(sos, x, y, edge); e.code != ErrorCode::kOk) return e;
  return Eigen::VectorXd(y.segment(edge, x.size()));
}

Expected<Eigen::VectorXd> savgol(const Eigen::VectorXd& x, int window, int polyorder, int deriv,
                                 double delta) {
  if (Error e = checkSignal(x); e.code != ErrorCode::kOk) return e;
  if (window < 1 || window % 2 == 0)
    return makeError(ErrorCode::kInvalidArgument,
                     "savgol: window " + std::to_string(window) + " must be odd and positive");
  if (polyorder < 0 || polyorder >= window)
    return makeError(ErrorCode::kInvalidArgument, "savgol: polyorder must be less than the window");
  if (deriv < 0) return makeError(ErrorCode::kInvalidArgument, "savgol: deriv must be >= 0");
  if (!(delta > 0.0)) return makeError(ErrorCode::kInvalidArgument, "savgol: delta must be > 0");
  if (x.size() < window)
    return makeError(ErrorCode::kInvalidArgument, "savgol: window " + std::to_string(window) +
                                                      " is longer than the signal (" +
                                                      std::to_string(x.size()) + ")");
  const int half = window / 2;
  // Least-squares fit over centred abscissae s = -half..half; G maps a window to coefficients.
  Eigen::MatrixXd a(window, polyorder + 1);
  for (int i = 0; i < window; ++i) {
    for (int q = 0; q <= polyorder; ++q) a(i, q) = std::pow(static_cast<double>(i - half), q);
  }
  const Eigen::MatrixXd g = a.completeOrthogonalDecomposition().pseudoInverse();
  // Row vector evaluating the deriv-th derivative of the fitted polynomial at s.
  auto evaluator = [&](double s) {
    Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(polyorder + 1);
    for (int q = deriv; q <= polyorder; ++q) {
      double f = 1.0;
      for (int r = 0; r < deriv; ++r) f *= q - r;
      e[q] = f * std::pow(s, q - deriv);
    }
    return Eigen::RowVectorXd(e * g / std::pow(delta, deriv));
  };
  const Eigen::Index n = x.size();
  Eigen::VectorXd y(n);
  const Eigen::RowVectorXd h = evaluator(0.0);
  for (Eigen::Index k = half; k < n - half; ++k) y[k] = h.dot(x.segment(k - half, window));
  for (int k = 0; k < half; ++k) {
    y[k] = evaluator(static_cast<double>(k - half)).dot(x.head(window));
    y[n - half + k] = evaluator(static_cast<double>(k + 1)).dot(x.tail(window));
  }
  return y;
}

Eigen::VectorXd gradient(const Eigen::VectorXd& x, double ts) {
  const Eigen::Index n = x.size();
  Eigen::VectorXd g(n);
  if (n < 2) return Eigen::VectorXd::Zero(n);
  g[0] = (x[1] - x[0]) / ts;
  g[n - 1] = (x[n - 1] - x[n - 2]) / ts;
  for (Eigen::Index k = 1; k + 1 < n; ++k) g[k] = (x[k + 1] - x[k - 1]) / (2.0 * ts);
  return g;
}

Expected<Dataset> trim(const Dataset& d, Eigen::Index first, Eigen::Index last) {
  if (first < 0 || last > d.size() || last - first < 2) {
    return makeError(ErrorCode::kInvalidArgument,
                     "trim: range [" + std::to_string(first) + ", " + std::to_string(last) +
                         ") must keep at least 2 of " + std::to_string(d.size()) + " samples");
  }
  Dataset out = d;
  out.time = d.time.segment(first, last - first);
  out.u = d.u.middleCols(first, last - first);
  out.y = d.y.middleCols(first, last - first);
  return out;
}

Expected<Dataset> trimTime(const Dataset& d, double t0, double t1) {
  Eigen::Index first = 0;
  while (first < d.size() && d.time[first] < t0) ++first;
  Eigen::Index last = first;
  while (last < d.size() && d.time[last] < t1) ++last;
  return trim(d, first, last);
}

Eigen::VectorXd removeOffsets(Dataset& d, OffsetMode mode) {
  Eigen::VectorXd off(d.nu() + d.ny());
  std::string text;
  for (int i = 0; i < d.nu() + d.ny(); ++i) {
    auto row = i < d.nu() ? d.u.row(i) : d.y.row(i - d.nu());
    off[i] = (mode == OffsetMode::kMean || row.size() == 0) ? row.mean() : row[0];
    row.array() -= off[i];
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.17g", off[i]);
    text += (i ? ", " : "") + std::string(buf);
  }
  d.setMeta("offsets", text);
  return off;
}

Error lowpassDataset(Dataset& d, int order, double fc_hz) {
  const double wn = fc_hz * 2.0 * d.ts;
  Expected<Sos> sos = butterworthSos(order, wn);
  if (!sos.ok()) return sos.error();
  for (int i = 0; i < d.nu() + d.ny(); ++i) {
    auto row = i < d.nu() ? d.u.row(i) : d.y.row(i - d.nu());
    Expected<Eigen::VectorXd> f = sosfiltfilt(sos.value(), row.transpose());
    if (!f.ok()) return f.error();
    row = f.value().transpose();
  }
  d.setMeta("lowpass", "Butterworth order " + std::to_string(order) + ", zero phase, fc " +
                           std::to_string(fc_hz) + " Hz, all channels");
  return {};
}

Error appendSpeedFromPosition(Dataset& d, int position_output, const std::string& name, int window,
                              int polyorder) {
  if (position_output < 0 || position_output >= d.ny())
    return makeError(ErrorCode::kInvalidArgument,
                     "speed: no output " + std::to_string(position_output));
  const Eigen::VectorXd pos = d.y.row(position_output).transpose();
  Eigen::VectorXd v;
  if (window <= 1) {
    v = gradient(pos, d.ts);
  } else {
    Expected<Eigen::VectorXd> s = savgol(pos, window, polyorder, 1, d.ts);
    if (!s.ok()) return s.error();
    v = s.value();
  }
  d.y.conservativeResize(d.ny() + 1, Eigen::NoChange);
  d.y.row(d.ny() - 1) = v.transpose();
  const std::string& unit = d.outputs[static_cast<size_t>(position_output)].unit;
  d.outputs.push_back({name, unit.empty() ? std::string() : unit + "/s"});
  return {};
}

Expected<Eigen::VectorXd> decimate(const Eigen::VectorXd& x, int q) {
  if (q < 1) return makeError(ErrorCode::kInvalidArgument, "decimate: factor must be >= 1");
  if (q == 1) return x;
  Expected<Sos> sos = decimationFilter(q);
  if (!sos.ok()) return sos.error();
  Eigen::VectorXd f;
  Eigen::Index edge = 0;
  if (Error e = sosfiltfiltExtended(sos.value(), x, f, edge); e.code != ErrorCode::kOk) return e;
  const Eigen::Index m = (x.size() + q - 1) / q;
  Eigen::VectorXd out(m);
  for (Eigen::Index k = 0; k < m; ++k) out[k] = f[edge + k * q];
  return out;
}

Expected<Dataset> decimateDataset(const Dataset& d, int q) {
  if (Error e = validateDataset(d); e.code != ErrorCode::kOk) return e;
  if (q < 1) return makeError(ErrorCode::kInvalidArgument, "decimate: factor must be >= 1");
  // Everything but the samples is d's; the samples are filtered channel by channel in one
  // buffer (copies of the record were most of the memory identify touched afresh each call).
  Dataset out;
  out.inputs = d.inputs;
  out.outputs = d.outputs;
  out.metadata = d.metadata;
  out.reading_notes = d.reading_notes;
  const Eigen::Index m = (d.size() + q - 1) / q;
  out.time.resize(m);
  out.u.resize(d.nu(), m);
  out.y.resize(d.ny(), m);
  for (Eigen::Index k = 0; k < m; ++k) out.time[k] = d.time[k * q];
  Expected<Sos> sos = q > 1 ? decimationFilter(q) : Expected<Sos>(Sos());
  if (!sos.ok()) return sos.error();
  Eigen::VectorXd f;
  for (int i = 0; i < d.nu() + d.ny(); ++i) {
    const auto row = i < d.nu() ? d.u.row(i) : d.y.row(i - d.nu());
    auto to = i < d.nu() ? out.u.row(i) : out.y.row(i - d.nu());
    if (q == 1) {
      to = row;
      continue;
    }
    Eigen::Index edge = 0;
    if (Error e = sosfiltfiltExtended(sos.value(), row.transpose(), f, edge);
        e.code != ErrorCode::kOk)
      return e;
    for (Eigen::Index k = 0; k < m; ++k) to[k] = f[edge + k * q];
  }
  out.ts = d.ts * q;
  out.setMeta("decimated",
              "factor " + std::to_string(q) + ", Chebyshev I order 8 zero-phase anti-alias");
  return out;
}

}  // namespace motorlab::ident

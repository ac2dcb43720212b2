// Preprocessing of identification data: trimming, offsets, zero-phase smoothing, derivatives
// and decimation. Filters follow scipy.signal's definitions so results can be checked against
// it (butter, cheby1, filtfilt, sosfiltfilt, savgol_filter, decimate).
//
// Bias warning: a filter applied to one channel only changes the input-output relation the
// model sees (e.g. smoothing only the speed adds the filter's lag to the speed channel).
// Apply a filter to the inputs and the outputs alike (filterDataset does), or, when only a
// noisy output is smoothed, keep the filter far above the model bandwidth or weight that
// output less in the prediction-error fit.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/ident/dataset.hpp"
#include "core/ident/expected.hpp"

namespace motorlab::ident {

// Transfer function b(z)/a(z), coefficients in powers of z^-1, a[0] = 1.
struct TransferFunction {
  Eigen::VectorXd b;
  Eigen::VectorXd a;
};

// Second-order sections [b0 b1 b2 1 a1 a2], one row per section (scipy's sos layout).
using Sos = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;

// Digital Butterworth low-pass, as scipy.signal.butter(order, wn): wn is the cut-off as a
// fraction of the Nyquist frequency, 0 < wn < 1; bilinear transform with pre-warping.
Expected<TransferFunction> butterworth(int order, double wn);
Expected<Sos> butterworthSos(int order, double wn);
// Chebyshev type I low-pass, ripple rp [dB], as scipy.signal.cheby1(order, rp, wn).
Expected<Sos> chebyshev1Sos(int order, double rp_db, double wn);

// Zero-phase filtering as scipy.signal.filtfilt(b, a, x) with its defaults: odd extension by
// 3 max(len(a), len(b)) samples, steady-state initial conditions (lfilter_zi).
Expected<Eigen::VectorXd> filtfilt(const TransferFunction& tf, const Eigen::VectorXd& x);
// As scipy.signal.sosfiltfilt(sos, x): numerically safe for low cut-offs and high orders.
Expected<Eigen::VectorXd> sosfiltfilt(const Sos& sos, const Eigen::VectorXd& x);

// Savitzky-Golay filter as scipy.signal.savgol_filter(x, window, polyorder, deriv, delta,
// mode='interp'): least-squares polynomial over an odd window; the first and last window/2
// samples are evaluated from the polynomial fitted to the first / last window.
// delta is the sample spacing [s], used for derivatives (deriv >= 1 gives units per s^deriv).
Expected<Eigen::VectorXd> savgol(const Eigen::VectorXd& x, int window, int polyorder, int deriv = 0,
                                 double delta = 1.0);

// Central-difference derivative as numpy.gradient(x, ts) (one-sided at the ends) [unit/s].
Eigen::VectorXd gradient(const Eigen::VectorXd& x, double ts);

// Samples [first, last) kept; time restarts wherever it was (not shifted).
Expected<Dataset> trim(const Dataset& d, Eigen::Index first, Eigen::Index last);
// Samples with t0 <= time < t1 [s].
Expected<Dataset> trimTime(const Dataset& d, double t0, double t1);

enum class OffsetMode { kMean, kInitial };
// Subtracts each channel's mean (or its first sample) from u and y; the offsets removed are
// returned (u first, then y) and recorded in the metadata as 'offsets'.
Eigen::VectorXd removeOffsets(Dataset& d, OffsetMode mode = OffsetMode::kMean);

// Zero-phase Butterworth low-pass on every input and output alike (so the model is not
// biased), cut-off fc [Hz].
Error lowpassDataset(Dataset& d, int order, double fc_hz);

// Appends an output named `name` = d(position output)/dt by a Savitzky-Golay derivative
// (window samples, polynomial order; window <= 1 means numpy.gradient central differences).
Error appendSpeedFromPosition(Dataset& d, int position_output, const std::string& name,
                              int window = 0, int polyorder = 2);

// Decimation by an integer factor q with a zero-phase anti-alias filter, as
// scipy.signal.decimate(x, q, ftype='iir', zero_phase=True): Chebyshev I, order 8, 0.05 dB,
// cut-off 0.8 / q of Nyquist, then every q-th sample from the first. All channels alike.
Expected<Eigen::VectorXd> decimate(const Eigen::VectorXd& x, int q);
Expected<Dataset> decimateDataset(const Dataset& d, int q);

}  // namespace motorlab::ident

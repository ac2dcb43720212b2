// Model predictive control with an embedded integrator, after Liuping Wang, "Model Predictive
// Control System Design and Implementation Using MATLAB" (Springer 2009), ch. 1-2, as used by
// the paper (Eq. 3-4).
//
// Augmented model of the discrete plant (Ad, Bd, Cd), state xa(k) = [dx(k); y(k)]:
//   xa(k+1) = [Ad 0; Cd*Ad I] xa(k) + [Bd; Cd*Bd] du(k),   y(k) = [0 I] xa(k)
// Predictions over Np samples with Nc input moves: Y = F xa(k) + Phi dU.
// Cost: J = (Rs - Y)' Qbar (Rs - Y) + dU' Rbar dU, so H = Phi' Qbar Phi + Rbar.
// Unconstrained: dU* = H^-1 Phi' Qbar (Rs - F xa); receding horizon keeps the first move, so
//   du(k) = Ky r(k) - Kmpc xa(k) for a constant reference r.
// Constraints M dU <= gamma on u (duty), du and, optionally, outputs at a few horizon steps are
// enforced by Hildreth's quadratic programming procedure (Wang sec. 2.4) on the dual.
//
// How the paper's Table 1 is read: Np = 30, Nc = 4, Ts = 0.02 s; "R = 0.1" weighs dU
// (Rbar = 0.1 I); "Q = I(4x4)" cannot be an output weight for two outputs, so the output
// weights default to position 1, speed 0, and the speed reference is 0 unless set. Duty is in
// percent and limited to -100..100 by default.
//
// setup() precomputes everything and is the only place that can fail on parameters; step() is
// matrix-vector work into member buffers and never allocates (every matrix is bounded by the
// template maxima). Time is not read here: the caller steps once per Ts.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>

#include "core/common/status.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::mpc {

// Outcome of the QP in one step (kept apart from misuse errors, which are Status values).
enum class SolveStatus : std::uint8_t {
  kUnconstrainedOptimal,  // the unconstrained optimum violated nothing
  kConverged,             // Hildreth met its tolerance
  kIterationCap,          // stopped at the cap; the constraint violation is reported
};

const char* solveStatusName(SolveStatus s);

template <typename Scalar, int MaxNu, int MaxNy>
struct MpcConfig {
  using InputVector = model::BoundedVector<Scalar, MaxNu>;
  using OutputVector = model::BoundedVector<Scalar, MaxNy>;
  static constexpr Scalar kInf = std::numeric_limits<Scalar>::infinity();

  int np = 30;                // prediction horizon [samples]
  int nc = 4;                 // control horizon [moves]
  OutputVector outputWeight;  // diagonal of Q per output; empty = {1, 0, 0, ...}
  Scalar inputWeight = Scalar(0.1);  // R on each move du (Rbar = R I)
  // Bounds; -inf/inf disables a side. Empty vectors mean: u -100..100 %, du and y free.
  InputVector uMin, uMax;    // [duty %]
  InputVector duMin, duMax;  // [duty % per sample]
  OutputVector yMin, yMax;   // [output units]
  // Output bounds are imposed at this many horizon steps, spread evenly over 1..Np.
  int outputConstraintSteps = 0;
  int maxIterations = 200;  // Hildreth sweeps per step
  // Relative change of the multipliers that ends the iteration; float needs a looser one.
  Scalar tolerance = std::numeric_limits<Scalar>::epsilon() * Scalar(1e4);
};

template <typename Scalar, int MaxNu>
struct StepResult {
  model::BoundedVector<Scalar, MaxNu> u;   // input to apply now [duty %]
  model::BoundedVector<Scalar, MaxNu> du;  // its change from the last input
  SolveStatus status = SolveStatus::kUnconstrainedOptimal;
  int iterations = 0;        // Hildreth sweeps (0 when unconstrained optimal)
  int activeConstraints = 0; // multipliers > 0 at the end
  Scalar violation = Scalar(0);  // max(M dU - gamma), 0 when every constraint holds
};

template <typename Scalar_, int MaxNx, int MaxNu, int MaxNy, int MaxNp, int MaxNc,
          int MaxOutputSteps = 4>
class Mpc {
 public:
  using Scalar = Scalar_;
  using Model = model::StateSpace<Scalar, MaxNx, MaxNu, MaxNy>;
  using Config = MpcConfig<Scalar, MaxNu, MaxNy>;
  using Result = StepResult<Scalar, MaxNu>;
  static constexpr int kMaxNx = MaxNx;
  static constexpr int kMaxNu = MaxNu;
  static constexpr int kMaxNy = MaxNy;
  static constexpr int kMaxNp = MaxNp;
  static constexpr int kMaxNc = MaxNc;
  static constexpr int kMaxOutputSteps = MaxOutputSteps;
  static constexpr int kMaxAug = MaxNx + MaxNy;
  static constexpr int kMaxPred = MaxNp * MaxNy;
  static constexpr int kMaxMoves = MaxNc * MaxNu;
  static constexpr int kMaxConstraints = 4 * kMaxMoves + 2 * MaxOutputSteps * MaxNy;

  using StateVector = model::BoundedVector<Scalar, MaxNx>;
  using InputVector = model::BoundedVector<Scalar, MaxNu>;
  using OutputVector = model::BoundedVector<Scalar, MaxNy>;
  using AugVector = model::BoundedVector<Scalar, kMaxAug>;
  using PredVector = model::BoundedVector<Scalar, kMaxPred>;
  using MoveVector = model::BoundedVector<Scalar, kMaxMoves>;
  using ConstraintVector = model::BoundedVector<Scalar, kMaxConstraints>;

  // Validates the discrete plant model and the configuration and precomputes the gains and
  // QP matrices. On failure the previous setup stays in force. A successful retune keeps the
  // last applied input, so the next du starts from it: the switch is bumpless. Cold (it and its
  // helpers run once per design, not per step): GCC builds them for size, the device's flash.
  [[gnu::cold]] Status setup(const Model& discretePlant, const Config& config);

  // One control step from the augmented state [dx(k); y(k)] and a constant reference r
  // (ny values; entries with zero weight are ignored).
  Status step(const StateVector& dx, const OutputVector& y, const OutputVector& reference,
              Result& result);
  // The same with reference preview: trajectory = [r(k+1); ...; r(k+Np)], ny values each.
  Status stepPreview(const StateVector& dx, const OutputVector& y, const PredVector& trajectory,
                     Result& result);

  // The input that was really applied (after an e-stop, saturation elsewhere, manual mode),
  // so the next move starts from it.
  void setLastInput(const InputVector& u) { uPrev_ = u; }
  const InputVector& lastInput() const { return uPrev_; }
  // Forgets the last input (back to 0) and the warm start.
  void reset();

  bool isSetUp() const { return setUp_; }
  int nx() const { return nx_; }
  int nu() const { return nu_; }
  int ny() const { return ny_; }
  int np() const { return config_.np; }
  int nc() const { return config_.nc; }
  int constraintCount() const { return static_cast<int>(m_.rows()); }
  const Config& config() const { return config_; }

  // Design matrices (for tests, the GUI's comparison and export).
  const model::BoundedMatrix<Scalar, kMaxPred, kMaxAug>& F() const { return f_; }
  const model::BoundedMatrix<Scalar, kMaxPred, kMaxMoves>& Phi() const { return phi_; }
  const model::BoundedMatrix<Scalar, kMaxMoves, kMaxMoves>& H() const { return h_; }
  // First move of the unconstrained law du = Ky r - Kmpc xa.
  model::BoundedMatrix<Scalar, MaxNu, MaxNy> Ky() const { return kr_.topRows(nu_); }
  model::BoundedMatrix<Scalar, MaxNu, kMaxAug> Kmpc() const { return kx_.topRows(nu_); }
  const model::BoundedMatrix<Scalar, kMaxConstraints, kMaxMoves>& M() const { return m_; }

 private:
  [[gnu::cold]] Status validateConfig(const Model& plant, Config& config) const;
  [[gnu::cold]] void buildPredictionMatrices(const Model& plant, const Config& config);
  [[gnu::cold]] void buildConstraints(const Config& config);
  Status solve(Result& result);
  void fillConstraintBounds();

  Config config_{};
  bool setUp_ = false;
  int nx_ = 0, nu_ = 0, ny_ = 0;

  model::BoundedMatrix<Scalar, kMaxAug, kMaxAug> aa_;  // augmented A
  model::BoundedMatrix<Scalar, kMaxAug, MaxNu> ba_;    // augmented B
  model::BoundedMatrix<Scalar, kMaxPred, kMaxAug> f_;
  model::BoundedMatrix<Scalar, kMaxPred, kMaxMoves> phi_;
  model::BoundedMatrix<Scalar, kMaxMoves, kMaxMoves> h_;
  model::BoundedMatrix<Scalar, kMaxMoves, kMaxPred> kFull_;  // H^-1 Phi' Qbar
  model::BoundedMatrix<Scalar, kMaxMoves, kMaxAug> kx_;      // kFull F
  model::BoundedMatrix<Scalar, kMaxMoves, MaxNy> kr_;        // kFull Rbar_s

  // Constraints: rows are [u <= max; -u <= -min; du <= max; -du <= -min; y <= max; -y <= -min]
  // for the enabled sides only; kind_ records what each row bounds so gamma is cheap to fill.
  enum class RowKind : std::uint8_t { kUMax, kUMin, kDuMax, kDuMin, kYMax, kYMin };
  struct RowInfo {
    RowKind kind;
    std::uint8_t input;   // input (u, du rows) or output (y rows) index
    std::uint8_t step;    // horizon step (0-based) of the move or prediction
  };
  RowInfo rows_[kMaxConstraints]{};
  model::BoundedMatrix<Scalar, kMaxConstraints, kMaxMoves> m_;
  model::BoundedMatrix<Scalar, kMaxMoves, kMaxConstraints> g_;  // (1/2) H^-1 M'
  model::BoundedMatrix<Scalar, kMaxConstraints, kMaxConstraints> p_;  // M g_
  model::BoundedMatrix<Scalar, kMaxConstraints, kMaxAug> fRows_;  // F rows of y constraints

  // Step buffers.
  InputVector uPrev_;
  AugVector xa_;
  MoveVector dU_;
  MoveVector dUFree_;
  ConstraintVector gamma_;
  ConstraintVector d_;
  ConstraintVector lambda_;
};

// The two configurations everything uses. The device: plant order <= 6 (what one SET_MODEL
// frame carries), one input, two outputs, Np <= 50, Nc <= 6. The host: room for larger designs.
using DeviceMpc = Mpc<float, 6, 1, 2, 50, 6, 4>;
using HostMpc = Mpc<double, 8, 1, 2, 60, 10, 8>;
extern template class Mpc<float, 6, 1, 2, 50, 6, 4>;
extern template class Mpc<double, 8, 1, 2, 60, 10, 8>;

}  // namespace motorlab::mpc

// The MPC configurations the firmware and the host use, compiled once here.
#include "core/mpc/mpc_impl.hpp"

namespace motorlab::mpc {

const char* solveStatusName(SolveStatus s) {
  switch (s) {
    case SolveStatus::kUnconstrainedOptimal: return "unconstrained optimal";
    case SolveStatus::kConverged: return "converged";
    case SolveStatus::kIterationCap: return "iteration cap";
  }
  return "unknown";
}

template class Mpc<float, 6, 1, 2, 50, 6, 4>;
#if !defined(MOTORLAB_DEVICE_BUILD)
template class Mpc<double, 8, 1, 2, 60, 10, 8>;
#endif

}  // namespace motorlab::mpc

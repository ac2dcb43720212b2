// The device instantiations of the estimators: compiled into motorlab_core so that the firmware
// build checks their float path with -Werror=double-promotion and EIGEN_NO_MALLOC. The host
// instantiates double where it uses them.
#include "core/estimate/current.hpp"
#include "core/estimate/friction.hpp"
#include "core/estimate/kalman.hpp"

namespace motorlab::estimate {

template class FrictionEstimator<float, 6, 1, 2>;
template class CurrentEstimator<float, 6, 1, 2>;
template class KalmanEstimator<float, 6, 1, 2>;

}  // namespace motorlab::estimate

// The closed loop on the simulated rig, offline: the real device logic (firmware/app on the host
// board, the nonlinear plant as its motor) in virtual time, with no link and no wall clock. The
// commands go as an upload sends them (HELLO, SET_MODEL, SET_MPC, SET_ESTIMATOR, SET_REFERENCE,
// SET_MODE closed loop), then `duration` seconds of closed loop with the host's heartbeats.
// The Control page previews a design with it before anything is sent to a device.
#pragma once

#include <QString>
#include <optional>
#include <vector>

#include "core/model/state_space.hpp"
#include "core/protocol/messages.hpp"

namespace motorlab::app {

struct RigPreview {
  std::vector<protocol::Telemetry> samples;  // closed-loop telemetry, one per control period
  QString error;                             // empty when the run completed
  std::optional<protocol::FaultCode> fault;  // the device's fault when it stopped the run
  bool ok() const { return error.isEmpty(); }
};

// `discrete` at the device's control period. On a refused command the error names the command
// and the device's reason; when the device stops the run, `fault` says why.
RigPreview previewOnRig(const model::StateSpaceXd& discrete, const protocol::SetMpc& mpc,
                        const protocol::SetEstimator& estimator,
                        const protocol::SetReference& reference, double duration);

}  // namespace motorlab::app

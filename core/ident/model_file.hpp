// Model files: the identified model as JSON (continuous A, B, C, D; the discrete predictor gain
// K and initial state x0 at the sample time Ts; channel names and units; fit figures; dataset
// provenance), and exports as an Octave/MATLAB script and as a C header.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/ident/dataset.hpp"
#include "core/estimate/friction.hpp"
#include "core/ident/expected.hpp"
#include "core/ident/motor.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::ident {

// The friction-aware fit kept with a model (ident::identifyWithFriction): its own linear part,
// identified on the input less the friction, which the `friction` estimator runs on.
struct ModelFriction {
  estimate::FrictionModel<double> friction;  // dead band and levels [input unit]
  model::StateSpaceXd discrete;              // the linear part at the file's Ts
  Eigen::VectorXd fit;  // [%] per output: its stick-logic simulation on the estimation data
};

struct ModelFile {
  model::StateSpaceXd continuous;  // ts = 0
  double ts = 0.0;                 // sample time of the discrete form [s]
  Eigen::MatrixXd K;               // discrete predictor gain nx x ny (empty: none)
  Eigen::VectorXd x0;              // initial state of the estimation data (may be empty)
  // The model acts on u - input_offset (a constant offset estimated with the dynamics: a
  // friction or gravity force); empty = 0. JSON key "input_offset", optional. Every use of the
  // model applies it: validation and the design previews on the host; the device cannot yet
  // (app::workflow::deviceModelLimits says so wherever a model is sent).
  Eigen::VectorXd input_offset;
  std::vector<Channel> inputs;
  std::vector<Channel> outputs;
  Eigen::VectorXd fit_estimation;  // [%] per output (may be empty)
  Eigen::VectorXd fit_validation;  // [%] per output (may be empty)
  std::string method;              // e.g. "MOESP i=15 + PEM (simulation focus)"
  std::vector<std::pair<std::string, std::string>> dataset;  // provenance of the estimation data
  std::vector<std::string> notes;  // free text kept with the model (the paper's file has some)
  // Beyond the paper's linear model (version 2, both optional): the friction-aware fit, and the
  // armature's constants (ident::fitMotor: R, L, Ke, the dead band; rows and residual as fitted).
  std::optional<ModelFriction> friction;
  std::optional<MotorFit> armature;

  // ZOH discretisation at ts (C, D unchanged).
  Expected<model::StateSpaceXd> discrete() const;
};

// The model file format "motorlab-model", version 2 (version 1 files, which have no "friction"
// or "armature", still load): every key checked, a missing one, a wrong type, a value out of
// range or an unknown key is an error naming it.
// readModelJson's messages start with the path, once.
Expected<std::string> modelToJson(const ModelFile& m);
Expected<ModelFile> modelFromJson(const std::string& text);
Error writeModelJson(const ModelFile& m, const std::string& path);
Expected<ModelFile> readModelJson(const std::string& path);

// An Octave/MATLAB script defining Ac, Bc, Cc, Dc, Ts, K, x0 and, with the control package,
// sysc = ss(Ac, Bc, Cc, Dc) and sysd = c2d(sysc, Ts) with names and units.
Expected<std::string> exportOctave(const ModelFile& m);
// A C header with the discrete model as static const double arrays (row-major), sizes and Ts.
// `prefix` must be a C identifier.
Expected<std::string> exportCHeader(const ModelFile& m,
                                    const std::string& prefix = "motorlab_model");

}  // namespace motorlab::ident

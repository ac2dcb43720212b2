// Controller files (a session's controllers/*.json, motorlab-cli design --out): an MPC design,
// format "motorlab-controller".
//
//   {"format": "motorlab-controller", "version": 3, "Np": 30, "Nc": 4, "R": 0.1,
//    "output_weights": [1, 0], "u_limits_percent": [-100, 100], "du_limits_percent": [-100, 100],
//    "reference_preview": false, "estimator": "friction", "friction_feed_forward": false,
//    "Ts_s": 0.02, "constraints": 16, "Ky": [...], "Kmpc": [...],
//    "model": "models/model-001.json"}   (+ "y_min", "y_max")
//
// "estimator" is a word of core/protocol/estimator_names.hpp; the estimator's constants (the
// friction levels, R, L, Ke) are the model file's, not the controller's. Read strictly: a
// missing key, a wrong type, a value outside what SET_MPC carries (Np in [1, 60], ...), an
// estimator the table does not hold or an unknown key is an error naming the file, the key and
// what is allowed; nothing is narrowed. Version 2 (estimator sensorless or kalman, no
// "friction_feed_forward") and version 1 (the files before the version key: no "version", and
// "estimator", "reference_preview" and "model" optional) still load.
#pragma once

#include <QString>
#include <string>
#include <vector>

#include "core/protocol/messages.hpp"

namespace motorlab::app {

struct ControllerFile {
  protocol::SetMpc mpc;  // Np, Nc, R, weights, limits, preview and output-bound flags
  protocol::SetEstimator estimator;
  double ts = 0.0;               // [s] the control period it was designed for
  int constraints = 0;           // rows of M ΔU <= γ
  std::vector<double> ky, kmpc;  // the unconstrained gains, Δu = Ky r - Kmpc x
  QString model;                 // the model file it was designed on (may be empty)
};

std::string controllerToJson(const ControllerFile& c);
bool controllerFromJson(const std::string& text, ControllerFile& out, QString& error);
bool writeControllerFile(const ControllerFile& c, const QString& path, QString& error);
// Errors start with the path, once.
bool readControllerFile(const QString& path, ControllerFile& out, QString& error);

}  // namespace motorlab::app

// The rigs of issue 14's "Must show", identified once per process, and the runs it scores: the
// device's control period (core/sim) with the Table 1 MPC, judged by the encoder. Shared by the
// test (test_core_sim) and the full report with 10-minute drifts (bench_estimators).
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "core/plant/preset_json.hpp"
#include "core/sim/rig.hpp"

namespace motorlab::sim::test {

// The mismatch of the Must show: the rig's R 20 % above the identified value and a 50 mA offset
// on the current sensor (calibrated away at rest before each run).
inline constexpr double kMismatchR = 1.2;
inline constexpr double kMismatchOffsetA = 0.05;

struct IdentifiedRig {
  plant::PlantParams<double> params;  // as the preset states
  SenseScale scale;                   // the sensors' nominal constants
  Recording recording;                // the identification experiment
  RigModels models;
};

// The preset file at `path`, its identification experiment run on it and the models fitted to it;
// `quick` fits the linear models with one subspace candidate and 3 PEM iterations (debug builds:
// the replication's full search takes minutes under ASan). With `seed`, the plant's noise seed
// replaces the preset's (a copy of the preset with another "seed": another realisation of the
// sensors' noise), for the experiment and the runs.
inline std::unique_ptr<IdentifiedRig> identifyFile(const std::string& path, bool quick,
                                                   std::optional<std::uint32_t> seed = {}) {
  auto p = plant::loadPreset(path);
  if (!p.ok()) throw std::runtime_error(p.error().message);
  auto rig = std::make_unique<IdentifiedRig>();
  rig->params = p.value().params;
  if (seed) rig->params.seed = *seed;
  rig->scale = SenseScale::nominal(rig->params);
  Rig plant;
  if (!plant.configure(rig->params).ok()) throw std::runtime_error(path + ": bad plant");
  auto rec = recordExperiment(plant, identificationExperiment(), rig->scale);
  if (!rec.ok()) throw std::runtime_error(rec.error().message);
  RigIdentifyOptions o;
  if (quick) {
    o.linearHorizons = {15};
    o.linearPemIterations = 3;
    o.frictionPemIterations = 3;
  }
  auto models = identifyRig(rec.value(), o);
  if (!models.ok()) throw std::runtime_error(path + ": " + models.error().message);
  rig->recording = std::move(rec.value());
  rig->models = models.value();
  return rig;
}

// The same for resources/plants/NAME.json.
inline std::unique_ptr<IdentifiedRig> identify(const std::string& preset, bool quick,
                                               std::optional<std::uint32_t> seed = {}) {
  return identifyFile(std::string(MOTORLAB_RESOURCES_DIR) + "/plants/" + preset + ".json", quick,
                      seed);
}

inline const IdentifiedRig& identified(const std::string& preset, bool quick) {
  static std::map<std::string, std::unique_ptr<IdentifiedRig>> cache;
  const std::string key = preset + (quick ? ":quick" : "");
  if (auto it = cache.find(key); it != cache.end()) return *it->second;
  return *cache.emplace(key, identify(preset, quick)).first->second;
}

inline plant::PlantParams<double> mismatched(const plant::PlantParams<double>& p) {
  plant::PlantParams<double> m = p;
  m.R *= kMismatchR;
  m.currentSenseOffset += kMismatchOffsetA * m.currentSenseGain;
  return m;
}

// One run from rest on a fresh rig with the given parameters, the loop configured afresh (so an
// adapted R never carries over from another run).
// With feedForward, the friction feed-forward on (friction and current only).
inline RunTrace run(const IdentifiedRig& rig, const plant::PlantParams<double>& params,
                    Estimator estimator, const RunOptions& options, bool feedForward = false) {
  DeviceLoop loop;
  if (ident::Error e = loop.configure(rig.models, estimator, feedForward);
      e.code != ErrorCode::kOk) {
    throw std::runtime_error(e.message);
  }
  Rig plant;
  if (!plant.configure(params).ok()) throw std::runtime_error("bad plant");
  auto trace = loop.run(plant, options, rig.scale);
  if (!trace.ok()) throw std::runtime_error(trace.error().message);
  return trace.value();
}

// A step of `metres`, 15 s (the replication's): its final error, encoder − target [m].
inline double stepError(const IdentifiedRig& rig, const plant::PlantParams<double>& params,
                        Estimator estimator, double metres, bool feedForward = false) {
  RunOptions o;
  o.reference.amplitude = static_cast<float>(metres);
  o.duration = 15.0;
  return stepFinalError(run(rig, params, estimator, o, feedForward), metres);
}

// The 2 m, 10 s sine with preview over `seconds` (the replication's is 30 s).
inline RunTrace sine(const IdentifiedRig& rig, const plant::PlantParams<double>& params,
                     Estimator estimator, double seconds, bool feedForward = false) {
  RunOptions o;
  o.reference.kind = signal::ReferenceKind::kSine;
  o.reference.amplitude = 2.0f;
  o.reference.period = 10.0f;
  o.preview = true;
  o.duration = seconds;
  return run(rig, params, estimator, o, feedForward);
}

inline constexpr double kStepSizes[] = {0.2, 0.5, 1.0, 2.0, 5.0};

}  // namespace motorlab::sim::test

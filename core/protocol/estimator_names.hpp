// The one table of estimator kinds by name: the words of `--estimator` (motorlab-cli track and
// replicate), the Track page's choice, the keys of metrics.json's "estimators" and report.md's
// rows all come from it, in its order. A new EstimatorKind gets its row here and then appears in
// every one of them (the static_assert below fails until it has one). Header only: nothing of it
// reaches a firmware image that does not use it.
#pragma once

#include <cstddef>
#include <iterator>
#include <string_view>

#include "core/protocol/messages.hpp"

namespace motorlab::protocol {

struct EstimatorName {
  EstimatorKind kind;
  const char* name;         // the command-line word and the metrics key
  const char* description;  // one line for help texts and the GUI's tooltip
};

inline constexpr EstimatorName kEstimatorNames[] = {
    {EstimatorKind::kSensorless, "sensorless",
     "the identified model run open loop on the applied duty (the paper's)"},
    {EstimatorKind::kFriction, "friction",
     "the friction-aware fit run on the duty minus the friction it implies, with stick logic"},
    {EstimatorKind::kCurrent, "current",
     "back-EMF speed from the bridge's current and supply fused with the model in a Kalman filter"},
    {EstimatorKind::kKalman, "kalman", "the model corrected by the encoder in a Kalman filter"},
};
static_assert(std::size(kEstimatorNames) == static_cast<std::size_t>(EstimatorKind::kCount),
              "every EstimatorKind needs its row in kEstimatorNames");

// "unknown" for a kind the table does not hold.
constexpr const char* estimatorName(EstimatorKind kind) {
  for (const EstimatorName& e : kEstimatorNames)
    if (e.kind == kind) return e.name;
  return "unknown";
}

// False (out untouched) for a word the table does not hold.
constexpr bool estimatorFromName(std::string_view name, EstimatorKind& out) {
  for (const EstimatorName& e : kEstimatorNames) {
    if (name == e.name) {
      out = e.kind;
      return true;
    }
  }
  return false;
}

}  // namespace motorlab::protocol

// Tune to a spec: the operator states what the closed loop must do — step overshoot, settling
// time, sine RMS error, peak duty, a Δu limit — and the search finds MPC weights that do it, on
// the identified model and on the simulated rig (the device logic on the nonlinear plant with
// the chosen estimator, judged by the encoder), or shows that none in its search space does.
//
// The search: R (on Δu) and the speed weight, the position weight held at 1 (only their ratios
// shape the controller), optionally Np and Nc, everything else (duty limits, position limits,
// reference preview, the estimator) as in the base settings; a stated Δu limit is imposed as
// the design's Δu constraint. Every weight set is first scored on the linear model (milliseconds
// each); the rigBudget best of those are then run on the rig, which decides. The score of a
// candidate is its worst metric over its limit (≤ 1 meets the spec), so the best is the one with
// the most margin, or, when none meets it, the one that misses by the least.
//
// The Control page runs it in a worker thread (progress, cancel) and shows the trade-off;
// `motorlab-cli design --spec overshoot=10,settling=3,...` runs the same headless. Qt Core only.
#pragma once

#include <QJsonObject>
#include <QString>
#include <QStringList>
#include <atomic>
#include <optional>
#include <vector>

#include "app/workflow/design_preview.hpp"
#include "core/protocol/core_config.hpp"

namespace motorlab::app::workflow {

struct TuneSpec {
  std::optional<double> overshootPercent;  // step overshoot [% of the step]
  std::optional<double> settlingS;         // 2 % settling time of the step [s]
  std::optional<double> sineRmsM;          // RMS error over the sine's second period [m]
  std::optional<double> peakDutyPercent;   // largest |duty| in either run [%]
  std::optional<double> duLimitPercent;    // largest |Δu| per sample, imposed [%/sample]

  bool empty() const;
  // "overshoot=10,settling=3,rms=0.03,duty=80,du=10" (any subset, any order). False with the
  // key and what it allows in error.
  static bool parse(const QString& text, TuneSpec& out, QString& error);
  // The same form back ("overshoot=10,settling=3").
  QString text() const;
  // "overshoot <= 10 %, settling <= 3 s, ..." for people.
  QString describe() const;
};

struct TuneSpace {
  std::vector<double> r{0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10};
  std::vector<double> speedWeight{0, 0.02, 0.05, 0.1, 0.2, 0.5, 1};
  // Np, Nc: only with searchHorizons; the base's otherwise. Sets beyond the device's limits are
  // left out.
  bool searchHorizons = false;
  std::vector<int> np{20, 30, 40, 50};
  std::vector<int> nc{2, 4, 6};
  int rigBudget = 16;  // weight sets run on the rig; 0: every one
  protocol::DeviceLimits limits = protocol::kDeviceLimits;  // the connected device's, if any
  PreviewOptions preview;
  int size() const;  // weight sets the search will score (within the device's limits)
};

// What a candidate reached: on the rig when it ran there, else on the model.
struct TuneMetrics {
  double overshootPercent = 0;
  double settlingS = -1;  // -1: did not settle
  double sineRmsM = 0;
  double peakDutyPercent = 0;
  double peakDuPercent = 0;
};

struct TuneCandidate {
  protocol::SetMpc mpc;
  TuneMetrics model;          // on the linear model
  std::optional<TuneMetrics> rig;  // on the simulated rig, judged by the encoder
  QString rigError;           // the rig refused or stopped it (then it cannot meet the spec)
  double modelScore = 0;      // worst metric over its limit, on the model
  double score = 0;           // the same on the rig when it ran there, else the model's
  bool meets = false;         // on the rig, every stated limit held
  QStringList misses;         // "overshoot 12.1 % > 10 %", ... (on the rig, else the model)
};

struct TuneResult {
  TuneSpec spec;
  std::vector<TuneCandidate> candidates;  // every weight set scored, best first
  int rigRuns = 0;                        // how many ran on the rig
  bool met = false;                       // the best meets the spec on the rig
  // One paragraph: what was searched, what the best reaches, and whether the spec is met (or
  // that no weight set in the search space meets it, with what came closest).
  QString summary;
  const TuneCandidate* best() const { return candidates.empty() ? nullptr : &candidates.front(); }
  QJsonObject toJson() const;
};

// (fraction 0..1, what is being done); called from the searching thread.
using TuneProgress = FitProgress;

// `discrete` at the device's control period. Fails on an empty spec or base settings that cannot
// make a controller; a cancel returns kInternal "cancelled" (out keeps what was scored so far).
Step tuneToSpec(const model::StateSpaceXd& discrete, const protocol::SetMpc& base,
                const protocol::SetEstimator& estimator, const TuneSpec& spec,
                const TuneSpace& space, TuneResult& out, const TuneProgress& progress = {},
                const std::atomic<bool>* cancel = nullptr);

}  // namespace motorlab::app::workflow

// The fits the friction and current estimators run on, beyond the paper's linear model, from the
// recordings of an identification experiment, identified as the replication identifies them
// (core/sim identifyRig on the runs joined by rigRecording): the friction-aware fit (its own
// linear part, the Coulomb level per direction, the dead band) and the armature's constants
// (R, L, Ke). Shared by `motorlab-cli identify --friction-data` and the Identify page.
#pragma once

#include <QString>
#include <QStringList>
#include <vector>

#include "app/workflow/workflow.hpp"
#include "core/ident/model_file.hpp"
#include "core/protocol/messages.hpp"

namespace motorlab::app::workflow {

// The identification experiment (core/sim identificationExperiment) as the device's runs, in
// order: "random-pwm" (the replication's estimation run: 60 s, levels 40..60 %), "friction-map"
// (slow pairs of levels alternating in sign to ±25 % held 1 s each: the Coulomb level per
// direction) and "dead-band" (the same to ±6 % in 0.1 % steps: the dead band, from the
// current).
struct ExperimentRun {
  QString name;
  QString description;  // one line for --help and the Experiment page
  protocol::StartExcitation excitation;
};
std::vector<ExperimentRun> identificationRuns();

// What the recordings must show for the friction-aware fit: the input held at a low level
// (0 < |u| <= kSlowLevel) for kSlowHoldSeconds or longer somewhere (the friction map's
// staircase does; the paper's random PWM does not).
inline constexpr double kSlowLevel = 30.0;       // [duty %]
inline constexpr double kSlowHoldSeconds = 0.8;  // [s]

// The friction-aware fit and the armature's constants from `recordings` (run CSVs; the first is
// the estimation run the linear model was fitted on, on which the friction-aware fit's fit % is
// computed, beside the linear one). Fills model.friction and model.armature; the linear part of
// `model` is not changed; the friction-aware fit's has its order. Recordings without current
// and supply columns (a board without current sensing): the friction fit with a dead band of 0,
// no armature, and a note saying so.
// Fails with kDataError naming the problem: an unreadable recording, no slow low-amplitude
// segment (which experiment records one), a fit that does not converge.
Step identifyEstimatorFits(const QStringList& recordings, ident::ModelFile& model,
                           const Progress& progress, QStringList* notes = nullptr);

// The estimators' models from a model file (configureEstimator's input): the linear model, the
// friction-aware fit and the armature's constants when the file has them, discrete at ts (the
// device's control period; 0: the file's Ts). The friction-aware fit's linear part, kept at the
// file's Ts, is resampled (d2c, c2d) when they differ; fails with kDataError when it cannot be.
Step estimatorModelsOf(const ident::ModelFile& model, EstimatorModels& out, double ts = 0);

}  // namespace motorlab::app::workflow

// A controller design and what it will do, before anything is sent to a device: the MPC's gains
// on the discretised model (designController), a step and a sine in closed loop on the linear
// model itself and on the simulated rig (app::previewOnRig: the device logic on the nonlinear
// plant, with the chosen estimator), each scored as a tracking run is (trackingMetrics, against
// the encoder), and the control step's cost on the STM32F407.
//
// The Control page previews every edit with it (in a worker thread) and tune_to_spec scores its
// candidates with it; both see the same numbers. Qt Core only; thread-safe (it shares nothing).
#pragma once

#include <QJsonObject>
#include <QString>
#include <atomic>
#include <vector>

#include "app/files/controller_file.hpp"
#include "app/workflow/workflow.hpp"
#include "core/model/state_space.hpp"
#include "core/protocol/messages.hpp"

namespace motorlab::app::workflow {

struct PreviewOptions {
  double stepAmplitude = 2.0;  // [m], the paper's
  double sineAmplitude = 2.0;  // [m]
  double sinePeriod = 10.0;    // [s]
  double stepSeconds = 15.0;
  double sineSeconds = 20.0;  // two periods: the metrics score the second
  bool onRig = true;          // false: the linear model only (fast)
  // The model's input offset (ident::ModelFile::input_offset, empty = 0): the linear-model runs
  // subtract it as every host-side use of the model does.
  Eigen::VectorXd inputOffset;
};

// One closed-loop run of the preview.
struct PreviewTrace {
  std::vector<double> t, reference, position, u;  // on the linear model
  std::vector<double> encoder, estimate, rigDuty;  // on the rig; empty when it did not run
  // trackingMetrics of each run, plus peak_duty_percent and peak_du_percent (largest |u| and
  // |Δu| per sample); rig empty when it did not run.
  QJsonObject model, rig;
};

struct DesignPreview {
  protocol::SetMpc mpc;
  protocol::SetEstimator estimator;
  ControllerFile design;  // gains, constraint count, Ts; estimator filled in, model not
  LoopVerdict loop;       // whether the design holds its own model with no constraint active
  PreviewTrace step, sine;
  // Why a rig run is missing: the device logic refused the design or stopped the run (named
  // with its fault). The design itself still stands: the connected device decides in the end.
  QString rigError;
  int qpSweepsMax = 0;         // most QP iterations of one step on the rig
  double hostSolveUsMax = 0;   // the host's slowest step on the rig [µs]
  double stm32SolveUs = 0;     // estimated worst step on the STM32F407 [µs]
  // {loop (LoopVerdict::toJson), model_step, model_sine, device_step, device_sine} (each run a
  // PreviewTrace's metrics) and device_error when rigError is set.
  QJsonObject metrics() const;
};

// The design and its previews. Fails (nothing previewed) when the settings or the model cannot
// make a controller, naming the parameter; a cancel returns kInternal "cancelled".
Step previewDesign(const model::StateSpaceXd& discrete, const protocol::SetMpc& mpc,
                   const protocol::SetEstimator& estimator, const PreviewOptions& options,
                   DesignPreview& out, const std::atomic<bool>* cancel = nullptr);

// Worst-case multiply-adds of one control step (predictions F·xa, the free response projected
// on Φ, `sweeps` Hildreth sweeps over every constraint row) at about three cycles each on a
// 168 MHz Cortex-M4F with its operand loads [µs].
double stm32StepMicroseconds(const model::StateSpaceXd& discrete, const protocol::SetMpc& mpc,
                             int constraints, int sweeps);

// A settling time for people: "2.31 s", or "> 15 s (not settled by the end)" for
// stepMetrics' -1 on a run of `within` seconds.
QString settlingText(double seconds, double within);

}  // namespace motorlab::app::workflow

// IdentifyWorker: fits a model off the GUI thread. One fit at a time runs in its own QThread
// (core/ident is pure, thread-safe code that shares nothing with the GUI): preprocessing,
// subspace candidates, prediction-error refinement, then the simulation fit of the final model
// on the estimation and validation data. Progress comes back as queued signals; cancel() stops
// the refinement within one residual evaluation (ident::PemOptions::cancel).
//
// What the fit sees and what it is judged on: offsets are removed from both data sets alike;
// smoothing and decimation shape the estimation data only. The fits [%] are always computed on
// the unfiltered data at the recorded rate, and the model is kept in continuous time with the
// recorded Ts, so a model fitted on decimated data runs on the device unchanged.
//
// Threading: construct, start, cancel and read results from the GUI thread; signals arrive
// there too. The destructor cancels a running fit and waits for it.
#pragma once

#include <QObject>
#include <QString>
#include <atomic>
#include <functional>
#include <memory>

#include "core/ident/dataset.hpp"
#include "core/ident/model_file.hpp"
#include "core/ident/preprocess.hpp"
#include "core/ident/validate.hpp"

class QThread;

namespace motorlab::ui {

struct IdentifySettings {
  int order = 4;
  double smoothHz = 8.0;  // zero-phase 2nd-order Butterworth on inputs and outputs alike; 0 = off
  // The model has no constant term. kInputMean: the estimation run's mean input (a friction or
  // gravity offset) is subtracted from both runs; kInitialOutputs: each run's outputs start at 0.
  enum class Offsets { kNone, kInputMean, kInitialOutputs } offsets = Offsets::kNone;
  int decimate = 1;            // integer factor, with anti-alias filter; 1 = off
  int horizon = 0;             // subspace block rows; 0 = try 15, 10, 20 and keep the best
  int weighting = -1;          // an ident::Weighting; -1 = try MOESP, CVA, N4SID and keep the best
  bool refine = true;          // prediction-error refinement after the subspace start
  bool pinIntegrator = false;  // keep the pole nearest s = 0 an exact integrator
  int maxIterations = 40;
};

struct IdentifyRequest {
  ident::Dataset estimation;
  ident::Dataset validation;  // size() == 0: none
  IdentifySettings settings;
};

struct IdentifyResult {
  ident::ModelFile model;          // continuous, Ts of the data, fits filled in
  Eigen::VectorXd singularValues;  // of the chosen subspace candidate, largest first
  int horizon = 0;
  QString weighting;
  int pemIterations = 0;
  double seconds = 0;  // wall time of the fit
  // The data the fits are computed on (offsets removed, unfiltered) and the model's output.
  ident::Dataset estimationData;
  ident::Comparison estimation;
  ident::Dataset validationData;  // size() == 0: none
  ident::Comparison validation;
};

// Removes the offsets of IdentifySettings::Offsets from the estimation data and, alike, from the
// validation data (either may be null; the input mean needs the estimation data).
void removeOffsets(IdentifySettings::Offsets offsets, ident::Dataset* estimation,
                   ident::Dataset* validation);

// Simulation of a model on data from its best initial state: the comparison, or the reason.
ident::Expected<ident::Comparison> compareModel(const ident::ModelFile& model,
                                                const ident::Dataset& data);

class IdentifyWorker : public QObject {
  Q_OBJECT

 public:
  // (fraction 0..1, what is being done); called from the fitting thread.
  using ProgressFn = std::function<void(double, const QString&)>;

  explicit IdentifyWorker(QObject* parent = nullptr);
  ~IdentifyWorker() override;

  // False if a fit is already running.
  bool start(IdentifyRequest request);
  void cancel();
  bool isRunning() const { return m_thread != nullptr; }

  // Valid after finished(true).
  const IdentifyResult& result() const { return *m_result; }
  // After finished(false): why, and whether it was a cancel.
  QString errorString() const { return m_error; }
  bool wasCancelled() const { return m_cancelled; }

  // The fit itself, blocking. cancel and progress may be null. False with error set.
  static bool run(const IdentifyRequest& request, IdentifyResult& out, QString& error,
                  const std::atomic<bool>* cancel, const ProgressFn& progress);

 signals:
  void progress(double fraction, const QString& text);
  void finished(bool ok);

 private:
  QThread* m_thread = nullptr;
  std::atomic<bool> m_cancel{false};
  std::shared_ptr<IdentifyResult> m_result = std::make_shared<IdentifyResult>();
  QString m_error;
  bool m_cancelled = false;
};

}  // namespace motorlab::ui

// A model of the simulated rig as the Identify page would make it (random PWM, order 4,
// subspace + PEM), for the ui/ tests that need one without driving the Identify page.
#pragma once

#include <QDir>
#include <QString>
#include <memory>

#include "app/workflow/workflow.hpp"
#include "core/ident/model_file.hpp"

namespace motorlab::test {

// Records a 30 s excitation (half the paper's: enough for these tests, and PEM's cost halves)
// on the simulated device at 50x into dir and identifies it. False with the reason.
inline bool identifyRigModel(const QString& dir, ident::ModelFile& out, QString& error) {
  namespace wf = app::workflow;
  std::unique_ptr<app::DeviceLink> link;
  if (const wf::Step s = wf::connectDevice(QStringLiteral("sim:50"), link); !s.ok()) {
    error = s.message;
    return false;
  }
  const QString csv = QDir(dir).filePath(QStringLiteral("estimation.csv"));
  protocol::StartExcitation ex;
  ex.duration = 30.0f;
  const wf::Step ran = wf::runExperiment(*link, ex, csv, {});
  link->close();
  if (!ran.ok()) {
    error = ran.message;
    return false;
  }
  const wf::Step fit = wf::identifyModel(csv, {}, out, {});
  error = fit.message;
  return fit.ok();
}

}  // namespace motorlab::test

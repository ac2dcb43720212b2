// Workspace: what the pages of one operator session share. The open session folder (created on
// first need under the user's data folder when the operator has not chosen one), the
// experiment recordings in it, the current model (Identify -> Control), the current
// controller design (Control -> Track), and the session's log. Pages read and set these and
// listen to the signals; no page talks to another page directly.
//
// The log tells the session's story: every workflow action and its result, with the file it
// wrote (the pages and the main window write it; the log dock shows it). It is kept in the
// session folder as log.txt, one line per entry ("2026-12-15 14:02:11.305 [warning] ...");
// entries made before a session exists go into the first one that opens.
//
// The model is held behind a pointer so this header stays free of Eigen.
#pragma once

#include <QObject>
#include <QString>
#include <QStringList>
#include <memory>

#include "app/session/session.hpp"
#include "core/protocol/messages.hpp"

namespace motorlab::ident {
struct ModelFile;
}

namespace motorlab::ui {

enum class LogLevel { kInfo, kWarning, kFault };

class Workspace : public QObject {
  Q_OBJECT

 public:
  explicit Workspace(QObject* parent = nullptr);
  ~Workspace() override;

  // Session folder. open replaces the current one and reloads the model and controller from
  // its latest files; create starts an empty session and keeps the model and controller in use
  // (saveModel() writes the model into it).
  bool createSession(const QString& folder, const QString& name, QString& error);
  bool openSession(const QString& folder, QString& error);
  // The model and controller files the last openSession() could not load, each message naming
  // the file, the key and what is allowed (the latest good ones of each kind are in use).
  const QStringList& refusedFiles() const { return m_refused; }
  // Opens a new session in defaultSessionRoot() when none is open.
  bool ensureSession(QString& error);
  bool hasSession() const { return m_session.isOpen(); }
  const app::Session& session() const { return m_session; }
  // The folder new sessions go into by default (overridable for tests via
  // MOTORLAB_SESSION_ROOT).
  static QString defaultSessionRoot();

  // A new file path in the session (ensureSession first) and its registration.
  QString newPath(const QString& kind, const QString& stem, const QString& extension);
  bool addFile(const QString& kind, const QString& absolutePath, const QString& summary,
               QString& error);

  // Absolute paths of the session's experiment recordings, oldest first.
  QStringList experiments() const;

  // The current model (continuous, with its Ts and fit figures); null when there is none.
  const ident::ModelFile* model() const { return m_model.get(); }
  QString modelPath() const { return m_modelPath; }
  void setModel(const ident::ModelFile& model, const QString& path);
  // Writes the current model into the session if it has no file there yet (a preset, or a fit
  // not saved). False with the reason on a write error; true when there was nothing to do.
  bool saveModel(QString& error);

  // The current controller design: what the Control page designed and uploaded last.
  bool hasController() const { return m_hasController; }
  const protocol::SetMpc& controller() const { return m_mpc; }
  const protocol::SetEstimator& estimator() const { return m_estimator; }
  void setController(const protocol::SetMpc& mpc, const protocol::SetEstimator& estimator);

  // An entry of the session's log. A path inside the session is shown relative to it
  // (relative()).
  void log(LogLevel level, const QString& text);
  void log(const QString& text) { log(LogLevel::kInfo, text); }
  // Every entry so far, as written to log.txt.
  const QStringList& logLines() const { return m_logLines; }
  // A path relative to the session folder when it lies inside it, else as given.
  QString relative(const QString& path) const;
  QString logPath() const;  // the session's log.txt (empty without a session)

 signals:
  void sessionChanged();
  void experimentAdded(const QString& path);
  void runAdded(const QString& path);
  void modelChanged();
  void controllerChanged();
  void logged(motorlab::ui::LogLevel level, const QString& line);

 private:
  void reloadLatest();
  void writePendingLog();

  app::Session m_session;
  std::unique_ptr<ident::ModelFile> m_model;
  QString m_modelPath;
  bool m_hasController = false;
  protocol::SetMpc m_mpc;
  protocol::SetEstimator m_estimator;
  QStringList m_refused;
  QStringList m_logLines;
  int m_logWritten = 0;  // how many of m_logLines are in the session's log.txt
};

}  // namespace motorlab::ui

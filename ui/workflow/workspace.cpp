#include "ui/workflow/workspace.hpp"

#include <QDateTime>
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QStandardPaths>
#include <QTextStream>

#include "app/files/controller_file.hpp"
#include "app/files/file_refusal.hpp"
#include "core/ident/model_file.hpp"

namespace motorlab::ui {

Workspace::Workspace(QObject* parent) : QObject(parent) {}
Workspace::~Workspace() = default;

QString Workspace::defaultSessionRoot() {
  const QString env = qEnvironmentVariable("MOTORLAB_SESSION_ROOT");
  if (!env.isEmpty()) return env;
  return QDir(QStandardPaths::writableLocation(QStandardPaths::AppDataLocation))
      .filePath(QStringLiteral("sessions"));
}

bool Workspace::createSession(const QString& folder, const QString& name, QString& error) {
  app::Session s;
  if (!s.create(folder, name, error)) return false;
  m_session = s;
  // The model and the controller in use stay: the new session is where they are saved next
  // (a model loaded before any session existed must survive the session made for it).
  writePendingLog();
  emit sessionChanged();
  return true;
}

bool Workspace::openSession(const QString& folder, QString& error) {
  app::Session s;
  if (!s.open(folder, error)) return false;
  m_session = s;
  // What this window logged so far belongs to the session it goes on in.
  writePendingLog();
  reloadLatest();
  emit sessionChanged();
  return true;
}

bool Workspace::ensureSession(QString& error) {
  if (m_session.isOpen()) return true;
  const QString stamp = QDateTime::currentDateTime().toString(QStringLiteral("yyyyMMdd-HHmmss"));
  QString folder = QDir(defaultSessionRoot()).filePath(stamp);
  for (int i = 2; QFileInfo::exists(folder); ++i)
    folder = QDir(defaultSessionRoot()).filePath(QStringLiteral("%1-%2").arg(stamp).arg(i));
  return createSession(folder, QStringLiteral("session %1").arg(stamp), error);
}

QString Workspace::newPath(const QString& kind, const QString& stem, const QString& extension) {
  QString error;
  if (!ensureSession(error)) return {};
  return m_session.newPath(kind, stem, extension);
}

bool Workspace::addFile(const QString& kind, const QString& absolutePath, const QString& summary,
                        QString& error) {
  if (!ensureSession(error)) return false;
  if (!m_session.add(kind, absolutePath, summary, error)) return false;
  if (kind == QLatin1String("experiment")) emit experimentAdded(absolutePath);
  if (kind == QLatin1String("run")) emit runAdded(absolutePath);
  return true;
}

QStringList Workspace::experiments() const {
  QStringList out;
  for (const app::SessionEntry& e : m_session.entries())
    if (e.kind == QLatin1String("experiment")) out << QDir(m_session.root()).filePath(e.path);
  return out;
}

void Workspace::setModel(const ident::ModelFile& model, const QString& path) {
  m_model = std::make_unique<ident::ModelFile>(model);
  m_modelPath = path;
  emit modelChanged();
}

bool Workspace::saveModel(QString& error) {
  if (!m_model) return true;
  if (!m_modelPath.isEmpty() && m_modelPath.startsWith(m_session.root() + QLatin1Char('/')) &&
      QFileInfo::exists(m_modelPath)) {
    return true;
  }
  const QString path = newPath(QStringLiteral("model"), QStringLiteral("model"), QStringLiteral("json"));
  if (path.isEmpty()) {
    error = tr("no session folder to save the model in");
    return false;
  }
  const ident::Error e = ident::writeModelJson(*m_model, path.toStdString());
  if (e.code != ErrorCode::kOk) {
    error = QString::fromStdString(e.message);
    return false;
  }
  if (!addFile(QStringLiteral("model"), path, QString::fromStdString(m_model->method), error)) return false;
  m_modelPath = path;
  return true;
}

void Workspace::setController(const protocol::SetMpc& mpc, const protocol::SetEstimator& estimator) {
  m_mpc = mpc;
  m_estimator = estimator;
  m_hasController = true;
  emit controllerChanged();
}

QString Workspace::logPath() const {
  return m_session.isOpen() ? QDir(m_session.root()).filePath(QStringLiteral("log.txt")) : QString();
}

QString Workspace::relative(const QString& path) const {
  if (!m_session.isOpen() || !path.startsWith(m_session.root() + QLatin1Char('/'))) return path;
  return QDir(m_session.root()).relativeFilePath(path);
}

void Workspace::log(LogLevel level, const QString& text) {
  static const char* const kLevels[] = {"info", "warning", "fault"};
  const QString line =
      QStringLiteral("%1 [%2] %3")
          .arg(QDateTime::currentDateTime().toString(QStringLiteral("yyyy-MM-dd HH:mm:ss.zzz")),
               QLatin1String(kLevels[static_cast<int>(level)]), text);
  m_logLines << line;
  writePendingLog();
  emit logged(level, line);
}

void Workspace::writePendingLog() {
  if (!m_session.isOpen()) return;
  QFile f(logPath());
  if (m_logWritten >= m_logLines.size() ||
      !f.open(QIODevice::WriteOnly | QIODevice::Append | QIODevice::Text)) {
    return;  // nothing new, or the folder is gone: the dock still shows the entries
  }
  QTextStream out(&f);
  for (; m_logWritten < m_logLines.size(); ++m_logWritten) out << m_logLines[m_logWritten] << '\n';
}

void Workspace::reloadLatest() {
  m_model.reset();
  m_modelPath.clear();
  m_hasController = false;
  m_refused.clear();
  const QDir root(m_session.root());
  for (const app::SessionEntry& e : m_session.entries()) {
    const QString path = root.filePath(e.path);
    if (e.kind == QLatin1String("model")) {
      auto m = ident::readModelJson(path.toStdString());
      if (m.ok()) {
        m_model = std::make_unique<ident::ModelFile>(m.value());
        m_modelPath = path;
      } else {
        m_refused << app::fileRefusal(path, m.error().message);
      }
    } else if (e.kind == QLatin1String("controller")) {
      app::ControllerFile c;
      QString error;
      if (app::readControllerFile(path, c, error)) {
        m_mpc = c.mpc;
        m_estimator = c.estimator;
        m_hasController = true;
      } else {
        m_refused << error;
      }
    }
  }
  emit modelChanged();
  emit controllerChanged();
}

}  // namespace motorlab::ui

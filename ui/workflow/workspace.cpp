#include "ui/workflow/workspace.hpp"

#include <QDateTime>
#include <QDir>
#include <QFileInfo>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QStandardPaths>

#include "core/ident/model_file.hpp"

namespace motorlab::ui {

namespace {

// Reads back the SET_MPC fields of a controller file the Control page wrote (the format of
// app::cli::designController plus "estimator"). False if it is not one.
bool readController(const QString& path, protocol::SetMpc& mpc, protocol::SetEstimator& est) {
  QFile f(path);
  if (!f.open(QIODevice::ReadOnly)) return false;
  const QJsonObject o = QJsonDocument::fromJson(f.readAll()).object();
  if (o.value("format").toString() != QLatin1String("motorlab-controller")) return false;
  protocol::SetMpc m;
  m.np = static_cast<std::uint8_t>(o.value("Np").toInt(m.np));
  m.nc = static_cast<std::uint8_t>(o.value("Nc").toInt(m.nc));
  m.rWeight = static_cast<float>(o.value("R").toDouble(m.rWeight));
  const QJsonArray w = o.value("output_weights").toArray();
  for (int i = 0; i < w.size() && i < protocol::kMaxNy; ++i)
    m.outputWeight[static_cast<std::size_t>(i)] = static_cast<float>(w[i].toDouble());
  const QJsonArray u = o.value("u_limits_percent").toArray();
  if (u.size() == 2) {
    m.uMin = static_cast<float>(u[0].toDouble());
    m.uMax = static_cast<float>(u[1].toDouble());
  }
  const QJsonArray du = o.value("du_limits_percent").toArray();
  if (du.size() == 2) {
    m.duMin = static_cast<float>(du[0].toDouble());
    m.duMax = static_cast<float>(du[1].toDouble());
  }
  if (o.value("reference_preview").toBool()) m.flags |= protocol::SetMpc::kFlagReferencePreview;
  const QJsonArray ylo = o.value("y_min").toArray();
  const QJsonArray yhi = o.value("y_max").toArray();
  if (ylo.size() == protocol::kMaxNy && yhi.size() == protocol::kMaxNy) {
    m.flags |= protocol::SetMpc::kFlagOutputBounds;
    for (int i = 0; i < protocol::kMaxNy; ++i) {
      m.yMin[static_cast<std::size_t>(i)] = static_cast<float>(ylo[i].toDouble());
      m.yMax[static_cast<std::size_t>(i)] = static_cast<float>(yhi[i].toDouble());
    }
  }
  protocol::SetEstimator e;
  if (o.value("estimator").toString() == QLatin1String("kalman")) e.kind = protocol::EstimatorKind::kKalman;
  mpc = m;
  est = e;
  return true;
}

}  // namespace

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
  emit sessionChanged();
  return true;
}

bool Workspace::openSession(const QString& folder, QString& error) {
  app::Session s;
  if (!s.open(folder, error)) return false;
  m_session = s;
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

void Workspace::reloadLatest() {
  m_model.reset();
  m_modelPath.clear();
  m_hasController = false;
  const QDir root(m_session.root());
  for (const app::SessionEntry& e : m_session.entries()) {
    const QString path = root.filePath(e.path);
    if (e.kind == QLatin1String("model")) {
      auto m = ident::readModelJson(path.toStdString());
      if (m.ok()) {
        m_model = std::make_unique<ident::ModelFile>(m.value());
        m_modelPath = path;
      }
    } else if (e.kind == QLatin1String("controller")) {
      m_hasController = readController(path, m_mpc, m_estimator) || m_hasController;
    }
  }
  emit modelChanged();
  emit controllerChanged();
}

}  // namespace motorlab::ui

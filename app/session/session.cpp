#include "app/session/session.hpp"

#include <QDir>
#include <QFileInfo>
#include <QSaveFile>

#include "core/common/json/json.hpp"

namespace motorlab::app {

namespace {
constexpr const char* kManifest = "session.json";
constexpr const char* kFormat = "motorlab-session";
const QStringList kKinds{"experiment", "model", "controller", "run"};
}  // namespace

QString Session::folderOf(const QString& kind) { return kind + QLatin1Char('s'); }

bool Session::create(const QString& folder, const QString& name, QString& error) {
  QDir dir(folder);
  if (QFileInfo::exists(dir.filePath(kManifest))) {
    error = QStringLiteral("%1 already holds a session (session.json)").arg(folder);
    return false;
  }
  for (const QString& kind : kKinds) {
    if (!dir.mkpath(folderOf(kind))) {
      error = QStringLiteral("cannot create %1").arg(dir.filePath(folderOf(kind)));
      return false;
    }
  }
  root_ = dir.absolutePath();
  name_ = name.isEmpty() ? dir.dirName() : name;
  created_ = QDateTime::currentDateTimeUtc();
  entries_.clear();
  if (!save(error)) {
    root_.clear();
    return false;
  }
  return true;
}

bool Session::open(const QString& folder, QString& error) {
  const QString path = QDir(folder).filePath(kManifest);
  const auto doc = json::parseFile(path.toStdString());
  if (!doc.ok()) {
    error = QString::fromStdString(doc.error().toString());
    return false;
  }
  const json::Value& v = doc.value();
  const json::Value* format = v.find("format");
  if (format == nullptr || !format->isString() || format->asString() != kFormat) {
    error = QStringLiteral("%1: not a MotorLab session (format must be \"%2\")").arg(path, kFormat);
    return false;
  }
  QList<SessionEntry> entries;
  if (const json::Value* list = v.find("entries"); list != nullptr) {
    if (!list->isArray()) {
      error = QStringLiteral("%1: entries must be an array").arg(path);
      return false;
    }
    int i = 0;
    for (const json::Value& e : list->asArray()) {
      const json::Value* kind = e.find("kind");
      const json::Value* file = e.find("path");
      if (kind == nullptr || file == nullptr || !kind->isString() || !file->isString() ||
          !kKinds.contains(QString::fromStdString(kind->asString()))) {
        error = QStringLiteral("%1: entries[%2] needs a kind (%3) and a path").arg(path).arg(i).arg(kKinds.join('|'));
        return false;
      }
      SessionEntry entry;
      entry.kind = QString::fromStdString(kind->asString());
      entry.path = QString::fromStdString(file->asString());
      if (const json::Value* s = e.find("summary"); s != nullptr && s->isString()) entry.summary = QString::fromStdString(s->asString());
      if (const json::Value* c = e.find("created"); c != nullptr && c->isString()) entry.created = QDateTime::fromString(QString::fromStdString(c->asString()), Qt::ISODate);
      entries.append(entry);
      ++i;
    }
  }
  root_ = QFileInfo(path).absolutePath();
  const json::Value* n = v.find("name");
  name_ = n != nullptr && n->isString() ? QString::fromStdString(n->asString()) : QDir(root_).dirName();
  const json::Value* c = v.find("created");
  created_ = c != nullptr && c->isString() ? QDateTime::fromString(QString::fromStdString(c->asString()), Qt::ISODate) : QDateTime();
  entries_ = entries;
  return true;
}

QString Session::newPath(const QString& kind, const QString& stem, const QString& extension) const {
  const QDir dir(QDir(root_).filePath(folderOf(kind)));
  for (int i = 1;; ++i) {
    const QString candidate = dir.filePath(QStringLiteral("%1-%2.%3").arg(stem).arg(i, 3, 10, QLatin1Char('0')).arg(extension));
    if (!QFileInfo::exists(candidate)) return candidate;
  }
}

bool Session::add(const QString& kind, const QString& absolutePath, const QString& summary, QString& error) {
  if (!isOpen()) {
    error = QStringLiteral("no session is open");
    return false;
  }
  if (!kKinds.contains(kind)) {
    error = QStringLiteral("unknown entry kind '%1'").arg(kind);
    return false;
  }
  SessionEntry e;
  e.kind = kind;
  e.path = QDir(root_).relativeFilePath(absolutePath);
  e.summary = summary;
  e.created = QDateTime::currentDateTimeUtc();
  entries_.append(e);
  return save(error);
}

bool Session::save(QString& error) const {
  json::Value doc = json::Value::object();
  doc.set("format", kFormat);
  doc.set("version", 1);
  doc.set("name", name_.toStdString());
  doc.set("created", created_.toString(Qt::ISODate).toStdString());
  json::Value list = json::Value::array();
  for (const SessionEntry& e : entries_) {
    json::Value item = json::Value::object();
    item.set("kind", e.kind.toStdString());
    item.set("path", e.path.toStdString());
    item.set("summary", e.summary.toStdString());
    item.set("created", e.created.toString(Qt::ISODate).toStdString());
    list.push(std::move(item));
  }
  doc.set("entries", std::move(list));
  const auto text = json::write(doc);
  if (!text.ok()) {
    error = QString::fromStdString(text.error().toString());
    return false;
  }
  QSaveFile file(QDir(root_).filePath(kManifest));
  if (!file.open(QIODevice::WriteOnly | QIODevice::Text)) {
    error = QStringLiteral("cannot write %1: %2").arg(file.fileName(), file.errorString());
    return false;
  }
  file.write(QByteArray::fromStdString(text.value()));
  if (!file.commit()) {
    error = QStringLiteral("cannot write %1: %2").arg(file.fileName(), file.errorString());
    return false;
  }
  return true;
}

}  // namespace motorlab::app

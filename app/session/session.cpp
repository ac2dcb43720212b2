#include "app/session/session.hpp"

#include <QDir>
#include <QFileInfo>

#include "app/files/file_refusal.hpp"
#include "core/common/json_file.hpp"

namespace motorlab::app {

namespace {
constexpr const char* kManifest = "session.json";
constexpr const char* kFormat = "motorlab-session";
constexpr int kVersion = 1;
const QStringList kKinds{"experiment", "model", "controller", "run"};

QString text(const std::string& s) {
  return QString::fromStdString(s);
}

// An ISO 8601 time; an empty or malformed one is the problem of its node.
QDateTime readTime(const json_file::Node& n) {
  const std::string s = n.string();
  const QDateTime t = QDateTime::fromString(text(s), Qt::ISODate);
  if (!s.empty() && !t.isValid()) {
    n.fail(QStringLiteral("'%1' is not an ISO 8601 date and time").arg(text(s)).toStdString());
  }
  return t;
}
}  // namespace

QString Session::folderOf(const QString& kind) {
  return kind + QLatin1Char('s');
}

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
  const auto doc = json_file::readFile(path.toStdString());
  if (!doc.ok()) {
    error = fileRefusal(path, doc.error().message);
    return false;
  }
  json_file::Problem problem;
  const json_file::Node root(doc.value(), problem);
  json_file::formatVersion(root, kFormat, kVersion);
  root.onlyKeys({"format", "version", "name", "created", "entries"});
  const QString name = text(root.get("name").string());
  const QDateTime created = readTime(root.get("created"));
  QList<SessionEntry> entries;
  const json_file::Node list = root.get("entries");
  for (std::size_t i = 0; i < list.size() && problem.ok(); ++i) {
    const json_file::Node e = list.at(i);
    e.onlyKeys({"kind", "path", "summary", "created"});
    SessionEntry entry;
    entry.kind = text(e.get("kind").choice({"experiment", "model", "controller", "run"}));
    const json_file::Node file = e.get("path");
    entry.path = text(file.string());
    // Inside the session folder: relative, and not climbing out of it.
    const QString clean = QDir::cleanPath(entry.path);
    if (problem.ok() && (QDir::isAbsolutePath(clean) || clean == ".." || clean.startsWith("../"))) {
      file.fail(QStringLiteral("'%1' is outside the session folder").arg(entry.path).toStdString());
    }
    entry.summary = text(e.get("summary").string());
    entry.created = readTime(e.get("created"));
    entries.append(entry);
  }
  if (!problem.ok()) {
    error = QStringLiteral("%1: %2").arg(path, text(problem.message));
    return false;
  }
  root_ = QFileInfo(path).absolutePath();
  name_ = name.isEmpty() ? QDir(root_).dirName() : name;
  created_ = created;
  entries_ = entries;
  return true;
}

QString Session::newPath(const QString& kind, const QString& stem, const QString& extension) const {
  const QDir dir(QDir(root_).filePath(folderOf(kind)));
  for (int i = 1;; ++i) {
    const QString candidate = dir.filePath(
        QStringLiteral("%1-%2.%3").arg(stem).arg(i, 3, 10, QLatin1Char('0')).arg(extension));
    if (!QFileInfo::exists(candidate)) return candidate;
  }
}

bool Session::add(const QString& kind, const QString& absolutePath, const QString& summary,
                  QString& error) {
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
  using json_file::Json;
  Json list = Json::array();
  for (const SessionEntry& e : entries_) {
    list.push_back(Json{{"kind", e.kind.toStdString()},
                        {"path", e.path.toStdString()},
                        {"summary", e.summary.toStdString()},
                        {"created", e.created.toString(Qt::ISODate).toStdString()}});
  }
  const Json doc{{"format", kFormat},
                 {"version", kVersion},
                 {"name", name_.toStdString()},
                 {"created", created_.toString(Qt::ISODate).toStdString()},
                 {"entries", std::move(list)}};
  const QString path = QDir(root_).filePath(kManifest);
  if (const Error e = json_file::writeFile(path.toStdString(), doc); e.code != ErrorCode::kOk) {
    error = QStringLiteral("cannot write %1: %2").arg(path, text(e.message));
    return false;
  }
  return true;
}

}  // namespace motorlab::app

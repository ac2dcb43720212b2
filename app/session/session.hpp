// A session is a folder a user can open in Octave, MATLAB or Python (DESIGN.md):
//   session.json        manifest: name, created, and one entry per file below
//   experiments/*.csv   excitation recordings (header block of units and provenance)
//   models/*.json       identified models
//   controllers/*.json  MPC designs
//   runs/*.csv          closed-loop runs
// The manifest is rewritten (to a temporary file, then renamed) after every addition, so it is
// never half-written.
#pragma once

#include <QDateTime>
#include <QList>
#include <QString>

namespace motorlab::app {

struct SessionEntry {
  QString kind;     // experiment | model | controller | run
  QString path;     // relative to the session folder
  QString summary;  // one line for the user
  QDateTime created;
};

class Session {
 public:
  // Creates the folder layout (the folder may exist but must not hold a session.json yet).
  bool create(const QString& folder, const QString& name, QString& error);
  // Opens an existing session; a malformed manifest is an error naming the problem.
  bool open(const QString& folder, QString& error);

  bool isOpen() const { return !root_.isEmpty(); }
  QString root() const { return root_; }
  QString name() const { return name_; }
  const QList<SessionEntry>& entries() const { return entries_; }

  // A new, unused absolute path in the folder of kind ("experiments/<stem>-001.csv", ...).
  QString newPath(const QString& kind, const QString& stem, const QString& extension) const;
  // Adds an entry for a file inside the session and saves the manifest.
  bool add(const QString& kind, const QString& absolutePath, const QString& summary, QString& error);

  static QString folderOf(const QString& kind);  // "experiment" -> "experiments"

 private:
  bool save(QString& error) const;

  QString root_;
  QString name_;
  QDateTime created_;
  QList<SessionEntry> entries_;
};

}  // namespace motorlab::app

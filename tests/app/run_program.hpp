// Runs a program to its end for the command-line tests: exit code (-1 when it timed out, -2
// when it crashed), stdout and stderr. MOTORLAB_CLI_EXE is the test target's motorlab-cli.
#pragma once

#include <QProcess>
#include <QProcessEnvironment>
#include <QString>
#include <QStringList>

namespace motorlab::test {

struct Run {
  int code = -1;
  QString out, err;
};

// pathPrefix: put in front of PATH (the fake flash tools).
inline Run runProgram(const QString& program, const QStringList& args, int timeoutMs = 120000,
                      const QString& pathPrefix = {}) {
  QProcess p;
  if (!pathPrefix.isEmpty()) {
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.insert("PATH", pathPrefix + ":" + env.value("PATH"));
    p.setProcessEnvironment(env);
  }
  p.start(program, args);
  Run r;
  if (!p.waitForFinished(timeoutMs)) {
    p.kill();
    p.waitForFinished();
    r.err = "timed out";
    return r;
  }
  r.code = p.exitStatus() == QProcess::NormalExit ? p.exitCode() : -2;
  r.out = QString::fromUtf8(p.readAllStandardOutput());
  r.err = QString::fromUtf8(p.readAllStandardError());
  return r;
}

#ifdef MOTORLAB_CLI_EXE
inline Run cli(const QStringList& args, int timeoutMs = 120000, const QString& pathPrefix = {}) {
  return runProgram(QStringLiteral(MOTORLAB_CLI_EXE), args, timeoutMs, pathPrefix);
}
#endif

}  // namespace motorlab::test

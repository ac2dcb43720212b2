// motorlab: the MotorLab ground station.
//
//   motorlab [--connect sim|serial:/dev/ttyACM0] [--sim-speed X] [--theme light|dark|system]
//            [--excite | --demo [--demo-pause MS]] [--page NAME] [--size WxH]
//            [--screenshot DIR [--screenshot-delay MS]]
//
// --demo plays the whole workflow on the connected device (ui/workflow/guided_demo.hpp).
// --screenshot grabs every page (QWidget::grab) into DIR as <W>x<H>-<theme>-<NN>-<page>.png
// after the delay (after the demo, with --demo) and exits; tools/screenshots.sh runs it under
// xvfb-run.
#include <QApplication>
#include <QCommandLineParser>
#include <QDir>
#include <QTimer>
#include <algorithm>

#include "ui/connect/link_manager.hpp"
#include "ui/main_window.hpp"
#include "ui/pages/connect_page.hpp"
#include "ui/workflow/guided_demo.hpp"

using motorlab::ui::MainWindow;

namespace {

int grabAll(MainWindow& window, const QString& dir, const QString& tag) {
  if (!QDir().mkpath(dir)) {
    qCritical("motorlab: cannot create %s", qPrintable(dir));
    return 1;
  }
  const QStringList names = window.pageNames();
  int failures = 0;
  for (int i = 0; i < names.size(); ++i) {
    window.showPage(i);
    // Let the scopes redraw (their timer) and the layouts settle.
    QElapsedTimer t;
    t.start();
    while (t.elapsed() < 300) QApplication::processEvents(QEventLoop::AllEvents, 50);
    const QString path = QDir(dir).filePath(QStringLiteral("%1-%2-%3.png")
                                                .arg(tag)
                                                .arg(i + 1, 2, 10, QLatin1Char('0'))
                                                .arg(names[i].toLower()));
    if (!window.grab().save(path)) {
      qCritical("motorlab: cannot write %s", qPrintable(path));
      ++failures;
    } else {
      qInfo("motorlab: wrote %s", qPrintable(path));
    }
  }
  return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  QApplication::setOrganizationName(QStringLiteral("MotorLab"));
  QApplication::setApplicationName(QStringLiteral("motorlab"));
  QApplication::setApplicationVersion(QStringLiteral(MOTORLAB_VERSION_STRING));
  QApplication::setWindowIcon(QIcon(QStringLiteral(":/motorlab/motorlab-256.png")));
  QApplication::setDesktopFileName(QStringLiteral("motorlab"));

  QCommandLineParser parser;
  parser.setApplicationDescription(QStringLiteral("MotorLab ground station"));
  parser.addHelpOption();
  parser.addVersionOption();
  const QCommandLineOption connectOpt(QStringLiteral("connect"),
                                      QStringLiteral("Connect at start: sim or serial:PATH."),
                                      QStringLiteral("device"));
  const QCommandLineOption speedOpt(QStringLiteral("sim-speed"),
                                    QStringLiteral("Simulated device speed (1 = real time)."),
                                    QStringLiteral("x"));
  const QCommandLineOption themeOpt(
      QStringLiteral("theme"), QStringLiteral("light, dark or system."), QStringLiteral("theme"));
  const QCommandLineOption pageOpt(QStringLiteral("page"),
                                   QStringLiteral("Page to show (e.g. monitor)."),
                                   QStringLiteral("name"));
  const QCommandLineOption sizeOpt(QStringLiteral("size"), QStringLiteral("Window size WxH."),
                                   QStringLiteral("WxH"));
  const QCommandLineOption shotOpt(QStringLiteral("screenshot"),
                                   QStringLiteral("Grab every page into DIR and exit."),
                                   QStringLiteral("dir"));
  const QCommandLineOption delayOpt(QStringLiteral("screenshot-delay"),
                                    QStringLiteral("Wait before grabbing [ms], default 3000."),
                                    QStringLiteral("ms"), QStringLiteral("3000"));
  const QCommandLineOption exciteOpt(
      QStringLiteral("excite"), QStringLiteral("After connecting, start the default random-PWM "
                                               "excitation (for demonstrations and screenshots); "
                                               "the simulated device unless --connect says."));
  const QCommandLineOption demoOpt(
      QStringLiteral("demo"),
      QStringLiteral("After connecting, play the whole workflow: two experiments, a fit, the "
                     "Table 1 MPC designed and uploaded, a 2 m step and a 2 m sine. Connects to "
                     "the simulated device unless --connect names another."));
  const QCommandLineOption demoPauseOpt(
      QStringLiteral("demo-pause"),
      QStringLiteral("How long the demo stays on each page before and after a step [ms], "
                     "default 2500."),
      QStringLiteral("ms"), QStringLiteral("2500"));
  parser.addOptions({connectOpt, speedOpt, themeOpt, pageOpt, sizeOpt, shotOpt, delayOpt,
                     exciteOpt, demoOpt, demoPauseOpt});
  parser.process(app);

  MainWindow window;
  window.setTheme(parser.isSet(themeOpt) ? motorlab::ui::themeFromString(parser.value(themeOpt))
                                         : window.theme());
  if (parser.isSet(sizeOpt)) {
    const QStringList wh = parser.value(sizeOpt).split(QLatin1Char('x'));
    if (wh.size() == 2) {
      window.setWindowState(Qt::WindowNoState);
      window.resize(wh[0].toInt(), wh[1].toInt());
    }
  }
  if (parser.isSet(pageOpt)) {
    const QStringList names = window.pageNames();
    for (int k = 0; k < static_cast<int>(names.size()); ++k)
      if (names[k].compare(parser.value(pageOpt), Qt::CaseInsensitive) == 0) window.showPage(k);
  }
  window.show();

  // --demo and --excite need a device: the simulated one unless --connect names another.
  const QString choice = parser.isSet(connectOpt) ? parser.value(connectOpt)
                         : parser.isSet(demoOpt) || parser.isSet(exciteOpt) ? QStringLiteral("sim")
                                                                            : QString();
  if (!choice.isEmpty()) {
    auto* page = window.connectPage();
    const bool known = page->selectChoice(choice);
    bool ok = false;
    if (choice == QLatin1String("sim")) {
      ok = window.links().connectSimulated(
          parser.isSet(speedOpt) ? parser.value(speedOpt).toDouble() : 1.0);
    } else if (choice.startsWith(QLatin1String("serial:"))) {
      ok = window.links().connectSerial(choice.mid(7), 115200, true);
    }
    if (ok && parser.isSet(exciteOpt)) {
      auto* link = window.links().link();
      QObject::connect(
          link, &motorlab::app::DeviceLink::helloReceived, link,
          [link] {
            motorlab::protocol::StartExcitation e;  // the paper's random PWM, 60 s
            e.amplitude = 40.0f;
            e.positionLimit = 0.0f;  // the random PWM keeps the position bounded by itself
            link->send(e);
          },
          Qt::SingleShotConnection);
    }
    if (!ok)
      qWarning("motorlab: could not connect to %s%s", qPrintable(choice),
               known ? "" : " (not listed)");
  }

  motorlab::ui::GuidedDemo demo(window);
  bool demoDone = !parser.isSet(demoOpt);
  if (parser.isSet(demoOpt)) {
    QObject::connect(&demo, &motorlab::ui::GuidedDemo::finished, &window,
                     [&](bool ok, const QString& message) {
                       demoDone = true;
                       if (!ok) qWarning("motorlab: demo: %s", qPrintable(message));
                     });
    demo.start(60.0, std::max(0, parser.value(demoPauseOpt).toInt()));
  }

  if (parser.isSet(shotOpt)) {
    const QString dir = parser.value(shotOpt);
    const QString tag = QStringLiteral("%1x%2-%3")
                            .arg(window.width())
                            .arg(window.height())
                            .arg(motorlab::ui::themeToString(window.theme()));
    // After the delay, and with --demo once the demo is done.
    QTimer poll;
    QElapsedTimer since;
    since.start();
    QObject::connect(&poll, &QTimer::timeout, &window, [&] {
      if (!demoDone || since.elapsed() < parser.value(delayOpt).toInt()) return;
      poll.stop();
      const int rc = grabAll(window, dir, tag);
      window.close();
      QApplication::exit(rc);
    });
    poll.start(100);
    return QApplication::exec();
  }
  return QApplication::exec();
}

#include "ui/main_window.hpp"

#include <QActionGroup>
#include <QApplication>
#include <QCloseEvent>
#include <QDateTime>
#include <QDir>
#include <QDockWidget>
#include <QFileDialog>
#include <QFileInfo>
#include <QFrame>
#include <QHBoxLayout>
#include <QKeyEvent>
#include <QLabel>
#include <QListWidget>
#include <QMap>
#include <QMenuBar>
#include <QMessageBox>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QScrollArea>
#include <QSettings>
#include <QShortcut>
#include <QStackedWidget>
#include <QStatusBar>
#include <QToolBar>

#include "ui/connect/link_manager.hpp"
#include "ui/pages/connect_page.hpp"
#include "ui/pages/control_page.hpp"
#include "ui/pages/experiment_page.hpp"
#include "ui/pages/firmware_page.hpp"
#include "ui/pages/identify_page.hpp"
#include "ui/pages/monitor_panel.hpp"
#include "ui/pages/track_page.hpp"
#include "ui/protocol_text.hpp"
#include "ui/workflow/workflow_bar.hpp"
#include "ui/workflow/workspace.hpp"

namespace motorlab::ui {

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
  setObjectName(QStringLiteral("mainWindow"));
  setWindowTitle(tr("MotorLab"));
  setWindowIcon(QIcon(QStringLiteral(":/motorlab/motorlab-256.png")));
  m_links = new LinkManager(this);
  m_workspace = new Workspace(this);
  buildPages();
  buildSafetyBar();
  buildStatusBar();
  buildLogDock();
  buildMenus();
  connect(m_links, &LinkManager::linkChanged, this, &MainWindow::onLinkChanged);
  connect(m_links, &LinkManager::errorOccurred, this, [this](const QString& m) {
    log(LogLevel::kWarning, m);
    statusBar()->showMessage(m, 10000);
  });
  connect(m_workspace, &Workspace::sessionChanged, this, &MainWindow::onSessionChanged);
  connect(m_workspace, &Workspace::logged, this, &MainWindow::appendLogLine);
  // The workflow bar follows the link and everything the pages put into the session.
  connect(m_links, &LinkManager::linkChanged, this, &MainWindow::updateWorkflow);
  for (auto signal : {&Workspace::sessionChanged, &Workspace::modelChanged,
                      &Workspace::controllerChanged})
    connect(m_workspace, signal, this, &MainWindow::updateWorkflow);
  connect(m_workspace, &Workspace::experimentAdded, this, &MainWindow::updateWorkflow);
  connect(m_workspace, &Workspace::runAdded, this, &MainWindow::updateWorkflow);
  connect(m_controlPage, &ControlPage::deviceAnswered, this, &MainWindow::updateWorkflow);
  connect(m_workflow, &WorkflowBar::goTo, this, [this](WorkflowBar::Step step) {
    QWidget* pages[] = {m_connectPage, m_experimentPage, m_identifyPage, m_controlPage,
                        m_trackPage};
    showPage(pages[step]);
  });
  // The Firmware page's results are part of the story too.
  connect(m_firmwarePage, &FirmwarePage::flashFinished, this, [this](bool ok, const QString& m) {
    log(ok ? LogLevel::kInfo : LogLevel::kWarning,
        ok ? tr("Flashed the board: %1").arg(m) : tr("Flashing failed: %1").arg(m));
  });
  connect(m_firmwarePage, &FirmwarePage::toolsDetected, this,
          [this] { log(tr("Flashing tools: %1").arg(m_firmwarePage->toolSummary())); });
  resize(1280, 800);
  restoreSettings();
  updateLinkStatus();
  onSessionChanged();
  // Esc and Ctrl+Space reach the E-STOP before any widget, popups and dialogs included.
  qApp->installEventFilter(this);
}

MainWindow::~MainWindow() {
  qApp->removeEventFilter(this);
  // The dock reports itself hidden while QWidget's destructor tears the window down, when this
  // is no longer a MainWindow.
  disconnect(m_logDock, nullptr, this, nullptr);
  // Close the link while every page that listens to it is still whole.
  m_links->disconnectLink();
}

void MainWindow::buildPages() {
  auto* central = new QWidget(this);
  auto* column = new QVBoxLayout(central);
  column->setContentsMargins(4, 4, 4, 4);
  // The latch, above everything: why the device stopped and the way back.
  m_stoppedBanner = new QFrame(central);
  m_stoppedBanner->setObjectName(QStringLiteral("stoppedBanner"));
  m_stoppedBanner->setStyleSheet(QStringLiteral(
      "QFrame#stoppedBanner { background: #fdecea; border: 2px solid #c62828; border-radius: 4px; }"
      "QFrame#stoppedBanner QLabel { color: #8e0000; font-weight: bold; }"));
  auto* bannerRow = new QHBoxLayout(m_stoppedBanner);
  m_stoppedText = new QLabel(m_stoppedBanner);
  m_stoppedText->setObjectName(QStringLiteral("stoppedText"));
  m_stoppedText->setWordWrap(true);
  m_clearButton = new QPushButton(tr("Clear  (Ctrl+Shift+R)"), m_stoppedBanner);
  m_clearButton->setObjectName(QStringLiteral("clearFaultButton"));
  m_clearButton->setToolTip(
      tr("Re-arm the device (CLEAR_FAULT) once the cause has gone: the "
         "wheel at rest, the link back"));
  connect(m_clearButton, &QPushButton::clicked, this, [this] { clearFault(); });
  bannerRow->addWidget(m_stoppedText, 1);
  bannerRow->addWidget(m_clearButton);
  m_stoppedBanner->hide();
  auto* clearKey = new QShortcut(QKeySequence(Qt::CTRL | Qt::SHIFT | Qt::Key_R), this);
  connect(clearKey, &QShortcut::activated, this, [this] { clearFault(); });
  column->addWidget(m_stoppedBanner);
  m_workflow = new WorkflowBar(central);
  column->addWidget(m_workflow);
  auto* row = new QHBoxLayout;
  column->addLayout(row, 1);
  m_pageList = new QListWidget(central);
  m_pageList->setObjectName(QStringLiteral("pageList"));
  m_pageList->setToolTip(tr("Pages (Ctrl+1 … Ctrl+7)"));
  m_pageList->setSizePolicy(QSizePolicy::Fixed, QSizePolicy::Expanding);
  m_pageList->setSpacing(3);
  m_stack = new QStackedWidget(central);
  m_stack->setObjectName(QStringLiteral("pageStack"));

  m_connectPage = new ConnectPage(*m_links, m_stack);
  m_connectPage->setObjectName(QStringLiteral("connectPage"));
  m_monitor = new MonitorPanel(*m_links, m_stack);
  m_monitor->setObjectName(QStringLiteral("monitorPage"));
  m_experimentPage = new ExperimentPage(*m_links, *m_workspace, m_stack);
  m_experimentPage->setObjectName(QStringLiteral("experimentPage"));
  m_identifyPage = new IdentifyPage(*m_workspace, m_stack);
  m_identifyPage->setObjectName(QStringLiteral("identifyPage"));
  m_controlPage = new ControlPage(*m_links, *m_workspace, m_stack);
  m_controlPage->setObjectName(QStringLiteral("controlPage"));
  m_trackPage = new TrackPage(*m_links, *m_workspace, m_stack);
  m_trackPage->setObjectName(QStringLiteral("trackPage"));
  m_firmwarePage = new FirmwarePage(*m_links, m_stack);
  m_firmwarePage->setObjectName(QStringLiteral("firmwarePage"));
  // Each page sits in a scroll area: a page fills the window when it fits, and a small screen
  // scrolls it instead of the page forcing the window taller than the screen.
  const auto addPage = [this](QWidget* page, const QString& name) {
    auto* scroll = new QScrollArea(m_stack);
    scroll->setObjectName(page->objectName() + QStringLiteral("Scroll"));
    scroll->setFrameShape(QFrame::NoFrame);
    scroll->setWidgetResizable(true);
    scroll->setWidget(page);
    m_stack->addWidget(scroll);
    m_pageList->addItem(name);
  };
  addPage(m_connectPage, tr("Connect"));
  addPage(m_monitor, tr("Monitor"));
  addPage(m_experimentPage, tr("Experiment"));
  addPage(m_identifyPage, tr("Identify"));
  addPage(m_controlPage, tr("Control"));
  addPage(m_trackPage, tr("Track"));
  addPage(m_firmwarePage, tr("Firmware"));
  m_pageList->setFixedWidth(m_pageList->sizeHintForColumn(0) + 32);
  connect(m_pageList, &QListWidget::currentRowChanged, m_stack, &QStackedWidget::setCurrentIndex);
  m_pageList->setCurrentRow(0);
  for (int i = 0; i < m_stack->count(); ++i) {
    auto* sc = new QShortcut(QKeySequence(Qt::CTRL | static_cast<Qt::Key>(Qt::Key_1 + i)), this);
    connect(sc, &QShortcut::activated, this, [this, i] { showPage(i); });
  }
  row->addWidget(m_pageList);
  row->addWidget(m_stack, 1);
  setCentralWidget(central);
}

void MainWindow::buildSafetyBar() {
  auto* bar = new QToolBar(tr("Safety"), this);
  bar->setObjectName(QStringLiteral("safetyBar"));
  bar->setMovable(false);
  bar->setFloatable(false);
  bar->toggleViewAction()->setVisible(false);  // cannot be hidden
  bar->toggleViewAction()->setEnabled(false);
  m_estop = new QPushButton(tr("E-STOP  (Esc)"), bar);
  m_estop->setObjectName(QStringLiteral("estopButton"));
  m_estop->setToolTip(
      tr("Emergency stop: sends STOP; the device sets duty 0 %, turns the bridge off and latches "
         "until Clear.\nCtrl+Space anywhere; Esc too (while nothing moves, Esc first closes an "
         "open drop-down or dialog)."));
  m_estop->setMinimumHeight(36);
  m_estop->setStyleSheet(QStringLiteral(
      "QPushButton#estopButton { background: #c62828; color: white; font-weight: bold;"
      " border: 2px solid #8e0000; border-radius: 4px; padding: 4px 18px; }"
      "QPushButton#estopButton:pressed { background: #8e0000; }"));
  m_estop->setFocusPolicy(Qt::NoFocus);
  connect(m_estop, &QPushButton::clicked, this, [this] { emergencyStop(); });
  bar->addWidget(m_estop);
  addToolBar(Qt::TopToolBarArea, bar);
}

void MainWindow::buildStatusBar() {
  const auto make = [this](const char* name, const QString& tip) {
    auto* l = new QLabel(this);
    l->setObjectName(QString::fromLatin1(name));
    l->setToolTip(tip);
    statusBar()->addPermanentWidget(l);
    return l;
  };
  m_statusLink = make("statusLink", tr("Link state; lost = no valid frame for 1 s"));
  m_statusMode = make("statusMode", tr("Device mode from the latest telemetry"));
  m_statusFirmware = make("statusFirmware", tr("Firmware version (git hash) from HELLO_ACK"));
  m_statusRate = make("statusRate", tr("Valid frames received per second [1/s]"));
  m_statusErrors = make("statusErrors", tr("CRC / framing errors and lost frames, here and as "
                                           "the device counts them (LINK_COUNTERS)"));
  m_statusRtt = make("statusRtt", tr("Heartbeat round-trip time [ms]"));
  m_statusSession = make("statusSession", tr("The session folder recordings, models, "
                                             "controllers and runs are written to"));
  m_logToggle = new QPushButton(tr("Log"), this);
  m_logToggle->setObjectName(QStringLiteral("logToggle"));
  m_logToggle->setCheckable(true);
  m_logToggle->setChecked(true);
  m_logToggle->setFlat(true);
  m_logToggle->setFocusPolicy(Qt::NoFocus);
  m_logToggle->setToolTip(tr("Show or hide the log (View > Log)"));
  statusBar()->addPermanentWidget(m_logToggle);
}

void MainWindow::buildLogDock() {
  m_logDock = new QDockWidget(tr("Log"), this);
  m_logDock->setObjectName(QStringLiteral("logDock"));
  m_logView = new QPlainTextEdit(m_logDock);
  m_logView->setObjectName(QStringLiteral("logView"));
  m_logView->setReadOnly(true);
  m_logView->setMaximumBlockCount(5000);
  m_logView->setToolTip(tr("The session's story: every workflow action and its result, the "
                           "files written, the link's events, NACKs, FAULTs and the device's "
                           "LOG messages (also in the session folder as log.txt)"));
  m_logView->setLineWrapMode(QPlainTextEdit::NoWrap);
  m_logDock->setWidget(m_logView);
  m_logDock->setFeatures(QDockWidget::DockWidgetClosable | QDockWidget::DockWidgetMovable);
  addDockWidget(Qt::BottomDockWidgetArea, m_logDock);
  // About five lines: the latest steps in view without taking the pages' room.
  resizeDocks({m_logDock}, {m_logView->fontMetrics().lineSpacing() * 5 + 16}, Qt::Vertical);
  connect(m_logToggle, &QPushButton::toggled, m_logDock, &QDockWidget::setVisible);
  connect(m_logDock, &QDockWidget::visibilityChanged, this, [this](bool visible) {
    if (!isMinimized()) m_logToggle->setChecked(visible || m_logDock->isVisible());
  });
}

void MainWindow::buildMenus() {
  QMenu* file = menuBar()->addMenu(tr("&Session"));
  file->setObjectName(QStringLiteral("sessionMenu"));
  QAction* create = file->addAction(tr("&New session…"), this, [this] {
    const QString folder = QFileDialog::getExistingDirectory(
        this, tr("New session: choose or create an empty folder"), Workspace::defaultSessionRoot());
    if (!folder.isEmpty()) newSession(folder);
  });
  create->setShortcut(QKeySequence::New);
  QAction* open = file->addAction(tr("&Open session…"), this, [this] {
    const QString folder = QFileDialog::getExistingDirectory(
        this, tr("Open session: a folder with a session.json"), Workspace::defaultSessionRoot());
    if (!folder.isEmpty()) openSession(folder);
  });
  open->setShortcut(QKeySequence::Open);
  QAction* save = file->addAction(tr("&Save session"), this, [this] { saveSession(); });
  save->setShortcut(QKeySequence::Save);
  save->setToolTip(tr("Recordings, runs and controllers are saved as they happen; this also "
                      "writes the current model if it has no file in the session yet"));
  m_recentMenu = file->addMenu(tr("&Recent sessions"));
  m_recentMenu->setObjectName(QStringLiteral("recentMenu"));
  file->addSeparator();
  QAction* quit = file->addAction(tr("&Quit"), this, &QWidget::close);
  quit->setShortcut(QKeySequence::Quit);

  QMenu* view = menuBar()->addMenu(tr("&View"));
  view->addAction(m_logDock->toggleViewAction());
  QMenu* themes = view->addMenu(tr("&Theme"));
  auto* group = new QActionGroup(this);
  for (Theme t : {Theme::System, Theme::Light, Theme::Dark}) {
    QAction* a = themes->addAction(t == Theme::System  ? tr("System")
                                   : t == Theme::Light ? tr("Light")
                                                       : tr("Dark"));
    a->setCheckable(true);
    a->setData(themeToString(t));
    group->addAction(a);
    connect(a, &QAction::triggered, this, [this, t] { setTheme(t); });
  }
  connect(themes, &QMenu::aboutToShow, this, [this, group] {
    for (QAction* a : group->actions())
      a->setChecked(a->data().toString() == themeToString(m_theme));
  });

  QMenu* help = menuBar()->addMenu(tr("&Help"));
  help->addAction(tr("&Keyboard shortcuts"), this, [this] {
    QMessageBox::information(this, tr("Keyboard shortcuts"),
                             tr("E-STOP: Ctrl+Space, or Esc (while nothing moves Esc first closes "
                                "an open drop-down or dialog)\nClear a stop: Ctrl+Shift+R\n"
                                "Pages: Ctrl+1 … Ctrl+7\nQuit: Ctrl+Q\n"
                                "Scopes: mouse wheel zooms time, drag pans; Follow returns to "
                                "the latest samples"));
  });
  help->addAction(tr("&About MotorLab"), this, [this] {
    QMessageBox::about(this, tr("About MotorLab"),
                       tr("MotorLab %1\nSensorless position control of a DC motor with MPC.")
                           .arg(QStringLiteral(MOTORLAB_VERSION)));
  });
}

bool MainWindow::newSession(const QString& folder) {
  QString error;
  if (!m_workspace->createSession(folder, QString(), error)) {
    log(LogLevel::kWarning, tr("No new session: %1").arg(error));
    QMessageBox::warning(this, tr("New session"), error);
    return false;
  }
  log(tr("New session folder %1").arg(m_workspace->session().root()));
  return true;
}

bool MainWindow::openSession(const QString& folder) {
  QString error;
  if (!m_workspace->openSession(folder, error)) {
    log(LogLevel::kWarning, tr("Could not open the session: %1").arg(error));
    QMessageBox::warning(this, tr("Open session"), error);
    if (!QFileInfo::exists(QDir(folder).filePath(QStringLiteral("session.json")))) {
      m_recent.removeAll(QDir(folder).absolutePath());  // gone: no longer offered
      rebuildRecentMenu();
    }
    return false;
  }
  QMap<QString, int> kinds;
  for (const app::SessionEntry& e : m_workspace->session().entries()) ++kinds[e.kind];
  QStringList counts;
  for (auto it = kinds.cbegin(); it != kinds.cend(); ++it)
    counts << QStringLiteral("%1 %2%3").arg(it.value()).arg(it.key(), it.value() == 1 ? "" : "s");
  log(tr("Opened the session folder %1 (%2)")
          .arg(m_workspace->session().root(),
               counts.isEmpty() ? tr("empty") : counts.join(QStringLiteral(", "))));
  for (const QString& refused : m_workspace->refusedFiles())
    log(LogLevel::kWarning, tr("Not loaded: %1").arg(refused));
  return true;
}

bool MainWindow::saveSession() {
  QString error;
  if (!m_workspace->ensureSession(error) || !m_workspace->saveModel(error)) {
    log(LogLevel::kWarning, tr("Could not save the session: %1").arg(error));
    QMessageBox::warning(this, tr("Save session"), error);
    return false;
  }
  statusBar()->showMessage(tr("Session saved in %1").arg(m_workspace->session().root()), 5000);
  log(tr("Saved the session (%1)").arg(m_workspace->session().root()));
  return true;
}

void MainWindow::onSessionChanged() {
  if (!m_workspace->hasSession()) {
    setWindowTitle(tr("MotorLab"));
    m_statusSession->setText(tr("no session yet"));
    m_statusSession->setToolTip(tr("A session folder is created with the first recording (or "
                                   "Session > New)"));
    rebuildRecentMenu();
    return;
  }
  const app::Session& s = m_workspace->session();
  setWindowTitle(tr("%1 — MotorLab").arg(s.name()));
  m_statusSession->setText(s.name());
  m_statusSession->setToolTip(s.root());
  m_recent.removeAll(s.root());
  m_recent.prepend(s.root());
  while (m_recent.size() > 8) m_recent.removeLast();
  rebuildRecentMenu();
}

void MainWindow::rebuildRecentMenu() {
  m_recentMenu->clear();
  for (const QString& folder : m_recent) {
    m_recentMenu->addAction(folder, this, [this, folder] { openSession(folder); });
  }
  m_recentMenu->setEnabled(!m_recent.isEmpty());
}

QStringList MainWindow::pageNames() const {
  QStringList names;
  for (int i = 0; i < m_pageList->count(); ++i) names << m_pageList->item(i)->text();
  return names;
}

void MainWindow::showPage(int index) {
  if (index >= 0 && index < m_stack->count()) m_pageList->setCurrentRow(index);
}

void MainWindow::showPage(QWidget* page) {
  for (int i = 0; i < m_stack->count(); ++i) {
    if (auto* scroll = qobject_cast<QScrollArea*>(m_stack->widget(i)); scroll && scroll->widget() == page) {
      showPage(i);
      return;
    }
  }
}

int MainWindow::currentPage() const {
  return m_stack->currentIndex();
}

void MainWindow::setTheme(Theme theme) {
  m_theme = theme;
  applyTheme(theme);
  updateLinkStatus();  // its colours depend on the palette
}

void MainWindow::log(const QString& text) {
  m_workspace->log(LogLevel::kInfo, text);
}

void MainWindow::log(LogLevel level, const QString& text) {
  m_workspace->log(level, text);
}

void MainWindow::appendLogLine(LogLevel level, const QString& line) {
  // The dock shows the time of day, and the level only where the colour says more than
  // "info"; log.txt keeps the date and every level.
  QString shown = line.mid(11);
  shown.replace(QStringLiteral(" [info] "), QStringLiteral("  "));
  shown = shown.toHtmlEscaped();
  const bool dark = palette().color(QPalette::Base).lightness() < 128;
  switch (level) {
    case LogLevel::kInfo:
      m_logView->appendHtml(shown);
      break;
    case LogLevel::kWarning:
      m_logView->appendHtml(QStringLiteral("<span style=\"color:%1\">%2</span>")
                                .arg(dark ? QStringLiteral("#ffb74d") : QStringLiteral("#b35900"), shown));
      break;
    case LogLevel::kFault:
      m_logView->appendHtml(QStringLiteral("<span style=\"color:%1; font-weight:bold\">%2</span>")
                                .arg(dark ? QStringLiteral("#ef5350") : QStringLiteral("#c62828"), shown));
      break;
  }
}

void MainWindow::updateWorkflow() {
  const bool connected = m_link != nullptr && m_link->state() == app::DeviceLink::State::Connected &&
                         m_link->hasDeviceInfo();
  m_workflow->setStep(WorkflowBar::kConnect, connected,
                      connected ? m_link->description() : tr("no device"));
  const int experiments = static_cast<int>(m_workspace->experiments().size());
  m_workflow->setStep(WorkflowBar::kExperiment, experiments >= 2,
                      experiments == 0   ? tr("estimation and validation runs")
                      : experiments == 1 ? tr("1 recording; one more to validate on")
                                         : tr("%1 recordings").arg(experiments));
  const ident::ModelFile* model = m_workspace->model();
  m_workflow->setStep(WorkflowBar::kIdentify, model != nullptr,
                      model != nullptr ? tr("order %1").arg(model->continuous.nx()) : QString());
  const bool onDevice = connected && m_controlPage->acceptedCount() > 0;
  m_workflow->setStep(WorkflowBar::kControl, onDevice,
                      onDevice                        ? tr("on the device")
                      : m_workspace->hasController() ? tr("saved; upload it")
                                                     : QString());
  int runs = 0;
  for (const app::SessionEntry& e : m_workspace->session().entries())
    runs += e.kind == QLatin1String("run");
  m_workflow->setStep(WorkflowBar::kTrack, runs > 0,
                      runs > 0 ? tr("%1 run%2").arg(runs).arg(runs == 1 ? "" : "s") : QString());
}

bool MainWindow::emergencyStop() {
  if (m_links->emergencyStop()) {
    log(LogLevel::kFault, tr("E-STOP sent"));
    statusBar()->showMessage(tr("E-STOP sent"), 5000);
    return true;
  }
  log(LogLevel::kWarning, tr("E-STOP: no device connected, nothing to stop"));
  statusBar()->showMessage(tr("E-STOP: no device connected"), 5000);
  return false;
}

bool MainWindow::clearFault() {
  if (!m_link || m_link->deviceLatch() == protocol::FaultCode::kNone) return false;
  m_clearSeq = m_link->send(protocol::ClearFault{});
  if (m_clearSeq < 0) {
    m_stoppedText->setText(
        tr("Stopped: %1. Clear failed: %2")
            .arg(faultSummary(m_link->deviceLatch()), m_link->errorString()));
    return false;
  }
  log(tr("Clear sent (CLEAR_FAULT)"));
  return true;
}

bool MainWindow::motorDriven() const {
  return m_link != nullptr && m_link->state() != app::DeviceLink::State::Disconnected &&
         m_lastMode > static_cast<int>(protocol::Mode::kIdle);
}

void MainWindow::onLatchChanged(protocol::FaultCode cause) {
  if (cause == protocol::FaultCode::kNone) {
    if (m_stoppedBanner->isVisible()) log(tr("The device is re-armed"));
    m_stoppedBanner->hide();
    return;
  }
  m_stoppedText->setText(tr("Stopped: %1. Clear to continue.").arg(faultSummary(cause)));
  m_stoppedBanner->show();
}

bool MainWindow::belongsHere(QObject* watched) const {
  // This window, or a drop-down or dialog that opened from it (they are windows of their own).
  for (auto* w = qobject_cast<QWidget*>(watched); w != nullptr; w = w->parentWidget()) {
    if (w == this) return true;
  }
  return false;
}

bool MainWindow::eventFilter(QObject* watched, QEvent* event) {
  if (event->type() != QEvent::KeyPress || !belongsHere(watched)) return false;
  const auto* key = static_cast<QKeyEvent*>(event);
  const Qt::KeyboardModifiers mods = key->modifiers() & ~Qt::KeypadModifier;
  if (key->key() == Qt::Key_Space && mods == Qt::ControlModifier) {
    emergencyStop();
    return true;
  }
  if (key->key() != Qt::Key_Escape || mods != Qt::NoModifier) return false;
  // Nothing moves and a drop-down or dialog is open: Esc is theirs (it closes them).
  const bool overlay =
      QApplication::activePopupWidget() != nullptr || QApplication::activeModalWidget() != nullptr;
  if (!motorDriven() && overlay) return false;
  emergencyStop();
  return true;
}

void MainWindow::onLinkChanged(app::DeviceLink* link) {
  m_link = link;
  m_lastMode = -1;
  if (link) {
    log(tr("Connected to %1").arg(link->description()));
    connect(link, &app::DeviceLink::stateChanged, this, [this](app::DeviceLink::State s) {
      if (s == app::DeviceLink::State::Lost)
        log(LogLevel::kFault, tr("Link lost: no valid frame for 1 s"));
      if (s == app::DeviceLink::State::Connected) log(tr("The link is back"));
      updateLinkStatus();
      updateWorkflow();
    });
    connect(link, &app::DeviceLink::errorOccurred, this,
            [this](const QString& m) { log(LogLevel::kWarning, tr("Link error: %1").arg(m)); });
    connect(link, &app::DeviceLink::nackReceived, this, [this](const protocol::Nack& n) {
      log(LogLevel::kWarning, tr("The device refused %1: %2")
                                  .arg(messageName(n.type), app::nackReason(n)));
      if (static_cast<int>(n.seq) != m_clearSeq) return;
      m_clearSeq = -1;
      m_stoppedText->setText(tr("Stopped: %1. Not cleared: %2. Clear again when it has.")
                                 .arg(faultSummary(m_link->deviceLatch()), app::nackReason(n)));
    });
    connect(link, &app::DeviceLink::faultReceived, this, [this](const protocol::Fault& f) {
      log(LogLevel::kFault, tr("FAULT: %1 — the device stopped the motor (in %2, at %3 s of "
                               "device time); Clear to continue")
                                .arg(faultText(f), modeName(f.modeBefore))
                                .arg(static_cast<double>(f.timeUs) * 1e-6, 0, 'f', 2));
    });
    connect(link, &app::DeviceLink::logReceived, this, [this](int level, const QString& text) {
      // protocol::LogLevel: debug, info, warning, error.
      log(level >= 3 ? LogLevel::kFault : level == 2 ? LogLevel::kWarning : LogLevel::kInfo,
          tr("Device: %1").arg(text));
    });
    connect(link, &app::DeviceLink::helloReceived, this, [this](const protocol::HelloAck& h) {
      m_statusFirmware->setText(tr("firmware %1").arg(firmwareVersion(h)));
      updateWorkflow();
    });
    connect(link, &app::DeviceLink::latchChanged, this, &MainWindow::onLatchChanged);
    connect(link, &app::DeviceLink::deviceCountersReceived, this, &MainWindow::updateStatistics);
    connect(link, &app::DeviceLink::ackReceived, this, [this](quint8 seq, quint8) {
      if (static_cast<int>(seq) == m_clearSeq) m_clearSeq = -1;
    });
    connect(link, &app::DeviceLink::telemetryReceived, this, &MainWindow::onTelemetry);
    connect(link, &app::DeviceLink::statisticsChanged, this, &MainWindow::updateStatistics);
  } else {
    log(tr("Disconnected"));
  }
  m_clearSeq = -1;
  m_stoppedBanner->hide();  // a new link tells its latch in HELLO_ACK
  updateLinkStatus();
}

void MainWindow::onTelemetry(const protocol::Telemetry& t) {
  if (static_cast<int>(t.mode) == m_lastMode) return;
  m_lastMode = static_cast<int>(t.mode);
  m_statusMode->setText(tr("mode: %1").arg(modeName(t.mode)));
}

void MainWindow::updateLinkStatus() {
  QString text, color;
  const bool dark = palette().color(QPalette::Window).lightness() < 128;
  if (!m_link || m_link->state() == app::DeviceLink::State::Disconnected) {
    text = tr("disconnected");
    m_statusMode->setText(tr("mode: —"));
    m_statusFirmware->setText(tr("firmware: —"));
  } else if (m_link->state() == app::DeviceLink::State::Lost) {
    text = tr("link LOST");
    color = dark ? QStringLiteral("#ef5350") : QStringLiteral("#c62828");
  } else {
    text = tr("connected: %1").arg(m_link->description());
    color = dark ? QStringLiteral("#81c784") : QStringLiteral("#2e7d32");
  }
  m_statusLink->setText(text);
  m_statusLink->setStyleSheet(
      color.isEmpty() ? QString()
                      : QStringLiteral("QLabel { color: %1; font-weight: bold; }").arg(color));
  updateStatistics();
}

void MainWindow::updateStatistics() {
  if (!m_link || m_link->state() == app::DeviceLink::State::Disconnected) {
    m_statusRate->setText(tr("— frames/s"));
    m_statusErrors->setText(tr("errors: —"));
    m_statusRtt->setText(tr("RTT: —"));
    return;
  }
  const app::LinkStatistics& s = m_link->statistics();
  m_statusRate->setText(tr("%1 frames/s").arg(s.framesPerSecond, 0, 'f', 0));
  // Short in the bar, whole in the tooltip (and on the Connect page).
  QString errors = tr("CRC %1, lost %2").arg(s.crcErrors + s.framingErrors).arg(s.lostFrames);
  QString detail = tr("Here: CRC %1, framing %2, lost %3")
                       .arg(s.crcErrors)
                       .arg(s.framingErrors)
                       .arg(s.lostFrames);
  if (m_link->hasDeviceCounters()) {
    const protocol::LinkCountersReport& d = m_link->deviceCounters();
    errors += tr(" | device: CRC %1, dropped %2").arg(d.crcErrors + d.framingErrors).arg(d.droppedBytes);
    detail += tr("\nDevice: CRC %1, framing %2, dropped bytes %3, repeats %4")
                  .arg(d.crcErrors)
                  .arg(d.framingErrors)
                  .arg(d.droppedBytes)
                  .arg(d.duplicates);
  }
  m_statusErrors->setText(errors);
  m_statusErrors->setToolTip(detail);
  m_statusRtt->setText(s.rttMs < 0 ? tr("RTT: —") : tr("RTT %1 ms").arg(s.rttMs, 0, 'f', 1));
}

void MainWindow::saveSettings() const {
  QSettings settings;
  settings.setValue(QStringLiteral("window/geometry"), saveGeometry());
  settings.setValue(QStringLiteral("window/state"), saveState());
  settings.setValue(QStringLiteral("window/page"), currentPage());
  settings.setValue(QStringLiteral("window/theme"), themeToString(m_theme));
  settings.setValue(QStringLiteral("session/recent"), m_recent);
  m_connectPage->saveSettings(settings);
  m_controlPage->saveSettings(settings);
  m_trackPage->saveSettings(settings);
}

void MainWindow::restoreSettings() {
  const QSettings settings;
  if (settings.contains(QStringLiteral("window/geometry")))
    restoreGeometry(settings.value(QStringLiteral("window/geometry")).toByteArray());
  if (settings.contains(QStringLiteral("window/state")))
    restoreState(settings.value(QStringLiteral("window/state")).toByteArray());
  showPage(settings.value(QStringLiteral("window/page"), 0).toInt());
  m_theme = themeFromString(settings.value(QStringLiteral("window/theme")).toString());
  m_recent = settings.value(QStringLiteral("session/recent")).toStringList();
  rebuildRecentMenu();
  m_connectPage->restoreSettings(settings);
  m_controlPage->restoreSettings(settings);
  m_trackPage->restoreSettings(settings);
}

void MainWindow::closeEvent(QCloseEvent* event) {
  saveSettings();
  m_links->disconnectLink();
  event->accept();
}

}  // namespace motorlab::ui

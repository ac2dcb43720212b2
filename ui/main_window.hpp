// MainWindow: the pages of DESIGN.md in a sidebar (Connect, Monitor, Experiment, Identify,
// Control, Track, Firmware), the workflow bar above them (Connect → Experiment → Identify →
// Control → Track: what is done and what is next, ui/workflow/workflow_bar.hpp), a status bar
// (link state, mode, firmware version, frames/s, errors, RTT, session, the log's toggle), the
// log dock, and the E-STOP.
//
// The log dock shows the session's log (Workspace::log, kept as log.txt in the session): the
// pages' workflow actions and their results with the files they wrote, the link's events,
// NACKs, FAULTs and the device's LOG lines; warnings in orange, faults in red. It can be
// collapsed (the status bar's Log button, View > Log) and starts a few lines high.
//
// E-STOP: the red button in the top tool bar, which cannot be hidden or moved, and the keys
// Esc and Ctrl+Space, seen by an application-wide event filter before any widget. It sends
// protocol::Stop{} on the current link (every command sequence queued on it is cancelled
// first; the device sets u = 0, turns the bridge off and latches). Ctrl+Space and the button
// always stop. Esc stops while the motor is driven, even with a drop-down or a dialog open;
// while nothing moves, Esc closes the open drop-down or dialog and nothing else (without one
// open, it stops).
//
// Latched: the "Stopped: <cause>. Clear to continue" banner above the pages, with its Clear
// button (Ctrl+Shift+R), which sends CLEAR_FAULT; the device re-arms once the cause has gone
// (the wheel at rest), else the banner says why not.
//
// Session menu: New (a folder for a new session), Open (a folder with a session.json), Save
// (writes the current model into the session if it has no file there yet; recordings, runs and
// controllers are written as they happen), and the recent sessions. The window title names the
// open session. Pages share the session, the model and the controller through the Workspace.
//
// Settings (QSettings "MotorLab"/"motorlab"): window geometry and dock/tool-bar state, the
// current page, the theme, the recent sessions, and the last connection choice (device, baud,
// auto-reconnect, simulation speed). Restored by the constructor, saved on close.
//
// objectNames: pageList, pageStack, estopButton, stoppedBanner, stoppedText, clearFaultButton,
// workflowBar, logDock, logView, logToggle, statusLink, statusMode, statusFirmware, statusRate, statusErrors
// (the host's counters and the device's), statusRtt, statusSession; pages: connectPage,
// monitorPage, experimentPage, identifyPage, controlPage, trackPage, firmwarePage; menus:
// sessionMenu, recentMenu.
#pragma once

#include <QMainWindow>
#include <QStringList>

#include "app/link/device_link.hpp"
#include "ui/theme.hpp"
#include "ui/workflow/workspace.hpp"

class QLabel;
class QListWidget;
class QPlainTextEdit;
class QPushButton;
class QStackedWidget;
class QDockWidget;
class QMenu;

namespace motorlab::ui {

class ConnectPage;
class ControlPage;
class ExperimentPage;
class FirmwarePage;
class IdentifyPage;
class LinkManager;
class MonitorPanel;
class TrackPage;
class WorkflowBar;

class MainWindow : public QMainWindow {
  Q_OBJECT

 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  LinkManager& links() const { return *m_links; }
  ConnectPage* connectPage() const { return m_connectPage; }
  MonitorPanel* monitor() const { return m_monitor; }
  ExperimentPage* experimentPage() const { return m_experimentPage; }
  IdentifyPage* identifyPage() const { return m_identifyPage; }
  ControlPage* controlPage() const { return m_controlPage; }
  TrackPage* trackPage() const { return m_trackPage; }
  FirmwarePage* firmwarePage() const { return m_firmwarePage; }
  WorkflowBar* workflowBar() const { return m_workflow; }
  Workspace& workspace() const { return *m_workspace; }

  // What the session menu does once a folder is chosen; false with the reason logged and shown.
  bool newSession(const QString& folder);
  bool openSession(const QString& folder);
  bool saveSession();
  QStringList recentSessions() const { return m_recent; }

  // Page names as shown in the sidebar, in order.
  QStringList pageNames() const;
  void showPage(int index);
  void showPage(QWidget* page);  // one of the pages above
  int currentPage() const;

  void setTheme(Theme theme);
  Theme theme() const { return m_theme; }

  // An entry of the session's log (Workspace::log), shown in the log dock.
  void log(const QString& text);
  void log(LogLevel level, const QString& text);

  // What the E-STOP button and keys do. False if no link is open.
  bool emergencyStop();
  // What Clear does: CLEAR_FAULT to a latched device. False if there is nothing to clear.
  bool clearFault();
  // The last telemetry said the motor is driven (open loop, excitation, closed loop).
  bool motorDriven() const;

  void saveSettings() const;
  void restoreSettings();

 protected:
  void closeEvent(QCloseEvent* event) override;
  bool eventFilter(QObject* watched, QEvent* event) override;

 private:
  void buildPages();
  void buildSafetyBar();
  void buildStatusBar();
  void buildLogDock();
  void buildMenus();
  void onLinkChanged(app::DeviceLink* link);
  void onTelemetry(const protocol::Telemetry& t);
  void onLatchChanged(protocol::FaultCode cause);
  bool belongsHere(QObject* watched) const;
  void updateLinkStatus();
  void updateStatistics();
  void onSessionChanged();
  void rebuildRecentMenu();
  void appendLogLine(LogLevel level, const QString& line);
  void updateWorkflow();

  LinkManager* m_links = nullptr;
  Workspace* m_workspace = nullptr;
  app::DeviceLink* m_link = nullptr;
  ConnectPage* m_connectPage = nullptr;
  MonitorPanel* m_monitor = nullptr;
  ExperimentPage* m_experimentPage = nullptr;
  IdentifyPage* m_identifyPage = nullptr;
  ControlPage* m_controlPage = nullptr;
  TrackPage* m_trackPage = nullptr;
  FirmwarePage* m_firmwarePage = nullptr;
  QMenu* m_recentMenu = nullptr;
  QStringList m_recent;
  QLabel* m_statusSession = nullptr;
  QListWidget* m_pageList = nullptr;
  QStackedWidget* m_stack = nullptr;
  QPushButton* m_estop = nullptr;
  QWidget* m_stoppedBanner = nullptr;
  QLabel* m_stoppedText = nullptr;
  QPushButton* m_clearButton = nullptr;
  int m_clearSeq = -1;  // the CLEAR_FAULT waiting for its answer
  QDockWidget* m_logDock = nullptr;
  QPlainTextEdit* m_logView = nullptr;
  WorkflowBar* m_workflow = nullptr;
  QPushButton* m_logToggle = nullptr;
  QLabel* m_statusLink = nullptr;
  QLabel* m_statusMode = nullptr;
  QLabel* m_statusFirmware = nullptr;
  QLabel* m_statusRate = nullptr;
  QLabel* m_statusErrors = nullptr;
  QLabel* m_statusRtt = nullptr;
  int m_lastMode = -1;
  Theme m_theme = Theme::System;
};

}  // namespace motorlab::ui

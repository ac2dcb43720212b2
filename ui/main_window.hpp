// MainWindow: the pages of DESIGN.md in a sidebar (Connect, Monitor, Experiment, Identify,
// Control, Track, Firmware), a status bar (link state, mode, firmware version, frames/s,
// errors, RTT), a log dock (link errors, NACKs, FAULTs, device LOG lines), and the E-STOP.
//
// E-STOP: the red button in the top tool bar, which cannot be hidden or moved, and the
// shortcuts Esc and Ctrl+Space, active in the whole application. It sends protocol::Stop{}
// on the current link (the device sets u = 0 and goes idle, always honoured).
//
// Settings (QSettings "MotorLab"/"motorlab"): window geometry and dock/tool-bar state, the
// current page, the theme, and the last connection choice (device, baud, auto-reconnect,
// simulation speed). Restored by the constructor, saved on close.
//
// objectNames: pageList, pageStack, estopButton, logDock, logView, statusLink, statusMode,
// statusFirmware, statusRate, statusErrors, statusRtt; pages: connectPage, monitorPage,
// experimentPage, identifyPage, controlPage, trackPage, firmwarePage.
#pragma once

#include <QMainWindow>
#include <QStringList>

#include "app/link/device_link.hpp"
#include "ui/theme.hpp"

class QLabel;
class QListWidget;
class QPlainTextEdit;
class QPushButton;
class QStackedWidget;
class QDockWidget;

namespace motorlab::ui {

class ConnectPage;
class LinkManager;
class MonitorPanel;

class MainWindow : public QMainWindow {
  Q_OBJECT

 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  LinkManager& links() const { return *m_links; }
  ConnectPage* connectPage() const { return m_connectPage; }
  MonitorPanel* monitor() const { return m_monitor; }

  // Page names as shown in the sidebar, in order.
  QStringList pageNames() const;
  void showPage(int index);
  int currentPage() const;

  void setTheme(Theme theme);
  Theme theme() const { return m_theme; }

  // Appends a line to the log dock (with the wall-clock time).
  void log(const QString& text);

  // What the E-STOP button and shortcuts do. False if no link is open.
  bool emergencyStop();

  void saveSettings() const;
  void restoreSettings();

 protected:
  void closeEvent(QCloseEvent* event) override;

 private:
  void buildPages();
  void buildSafetyBar();
  void buildStatusBar();
  void buildLogDock();
  void buildMenus();
  void onLinkChanged(app::DeviceLink* link);
  void onTelemetry(const protocol::Telemetry& t);
  void updateLinkStatus();
  void updateStatistics();

  LinkManager* m_links = nullptr;
  app::DeviceLink* m_link = nullptr;
  ConnectPage* m_connectPage = nullptr;
  MonitorPanel* m_monitor = nullptr;
  QListWidget* m_pageList = nullptr;
  QStackedWidget* m_stack = nullptr;
  QPushButton* m_estop = nullptr;
  QDockWidget* m_logDock = nullptr;
  QPlainTextEdit* m_logView = nullptr;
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

// Firmware page: writes the STM32F407 Discovery image to the board with app::Flasher. Choose
// the bundled image (the firmware build's or the installed one) or a file; the page detects
// which of st-flash, openocd and dfu-util are on PATH (with their versions) and picks one;
// Flash shows the tool's progress and output and ends with the Flasher's message (no probe,
// wrong target, verify failure, tool missing...). A serial link to the board is closed first
// (STOP sent, then closed), and the page says so; the simulated device is left alone. The page
// says that flashing needs no serial link (the tools talk to the ST-LINK or the ROM bootloader
// over USB), and Detect says what it found.
//
// Widgets by objectName (tests find them so): imageCombo, browseImageButton, imageInfo,
// toolCombo, detectToolsButton, detectStatus, toolInfo, verifyCheck, resetCheck, flashButton,
// cancelFlashButton, flashProgress, flashStatus, linkNotice, flashLogView.
#pragma once

#include <QString>
#include <QStringList>
#include <QWidget>
#include <array>
#include <memory>

#include "app/flash/flasher.hpp"

class QCheckBox;
class QComboBox;
class QLabel;
class QPlainTextEdit;
class QProcess;
class QProgressBar;
class QPushButton;

namespace motorlab::ui {

class ProgressEta;

class LinkManager;

// Directories that may hold the bundled firmware images, in the order they are searched:
// $MOTORLAB_FIRMWARE_DIR, share/motorlab/firmware beside the installed executable, the data
// directories (~/.local/share, /usr/share, ...), then this source tree's firmware build.
QStringList firmwareImageDirs();
// The first `fileName` (e.g. "motorlab-fw-qemu.elf") in those directories, or empty.
QString findFirmwareImage(const QString& fileName);

class FirmwarePage : public QWidget {
  Q_OBJECT

 public:
  // The Discovery images the page offers; the QEMU image is not for a board.
  static constexpr const char* kBoardImageBin = "motorlab-fw-stm32f407.bin";
  static constexpr const char* kBoardImageElf = "motorlab-fw-stm32f407.elf";

  struct ToolStatus {
    QString path;     // empty: not on PATH
    QString version;  // from "--version"; empty when it did not say
    bool detecting = false;
  };

  explicit FirmwarePage(LinkManager& links, QWidget* parent = nullptr);
  ~FirmwarePage() override;

  // Re-reads the bundled images (keeps the current choice when it is still there).
  void refreshImages();
  // Chooses a file (what Browse does); it joins the image list.
  void setImagePath(const QString& path);
  QString imagePath() const;

  // Runs each tool's --version in the background; toolsDetected() when all have answered.
  void detectTools();
  bool isDetecting() const;
  ToolStatus toolStatus(app::FlashTool tool) const;
  // What the last detection found: "st-flash 1.7.0, openocd 0.12.0; not installed: dfu-util".
  QString toolSummary() const;
  // False when the tool is not installed (its entry is disabled).
  bool selectTool(app::FlashTool tool);
  app::FlashTool currentTool() const;

  // What the Flash button does. False (with *error and the status line) when it cannot start.
  bool startFlash(QString* error = nullptr);
  void cancelFlash();
  bool isFlashing() const;

 signals:
  void toolsDetected();
  void flashFinished(bool ok, QString message);

 private:
  void onVersionOutput(app::FlashTool tool, int exitCode);
  void onFlashFinished(bool ok, const QString& message);
  void updateImageInfo();
  void updateToolItems();
  void updateControls();
  void updateLinkNotice();
  void showStatus(bool ok, const QString& text);
  void pickDefaultTool();

  LinkManager& m_links;
  app::Flasher m_flasher;
  std::array<ToolStatus, 3> m_tools;
  std::array<std::unique_ptr<QProcess>, 3> m_probes;  // the --version runs
  bool m_closedLink = false;  // this flash closed the serial link to the board
  std::unique_ptr<ProgressEta> m_eta;

  QComboBox* m_image = nullptr;
  QPushButton* m_browse = nullptr;
  QLabel* m_imageInfo = nullptr;
  QComboBox* m_tool = nullptr;
  QPushButton* m_detect = nullptr;
  QLabel* m_toolInfo = nullptr;
  QLabel* m_detectStatus = nullptr;
  QCheckBox* m_verify = nullptr;
  QCheckBox* m_reset = nullptr;
  QPushButton* m_flash = nullptr;
  QPushButton* m_cancel = nullptr;
  QProgressBar* m_progress = nullptr;
  QLabel* m_status = nullptr;
  QLabel* m_linkNotice = nullptr;
  QPlainTextEdit* m_log = nullptr;
};

}  // namespace motorlab::ui

#include "ui/pages/firmware_page.hpp"

#include <QCheckBox>
#include <QComboBox>
#include <QCoreApplication>
#include <QDateTime>
#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QFontDatabase>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QPlainTextEdit>
#include <QProcess>
#include <QProgressBar>
#include <QPushButton>
#include <QRegularExpression>
#include <QStandardItemModel>
#include <QStandardPaths>
#include <QTimer>
#include <QVBoxLayout>

#include "ui/connect/link_manager.hpp"
#include "ui/workflow/progress_eta.hpp"

#ifndef MOTORLAB_FIRMWARE_BUILD_DIR
#define MOTORLAB_FIRMWARE_BUILD_DIR ""
#endif
#ifndef MOTORLAB_FIRMWARE_INSTALL_REL
#define MOTORLAB_FIRMWARE_INSTALL_REL "../share/motorlab/firmware"
#endif

namespace motorlab::ui {

using app::Flasher;
using app::FlashError;
using app::FlashTool;

namespace {

constexpr std::array<FlashTool, 3> kTools = {FlashTool::kStFlash, FlashTool::kOpenOcd,
                                             FlashTool::kDfuUtil};
constexpr int kVersionTimeoutMs = 3000;
constexpr int kChosenRole = Qt::UserRole + 1;  // true for a file the operator chose

std::size_t slot(FlashTool t) {
  return static_cast<std::size_t>(t);
}

bool isElf(const QString& path) {
  return QFileInfo(path).suffix().compare(QLatin1String("elf"), Qt::CaseInsensitive) == 0;
}

QString toolRole(FlashTool t) {
  switch (t) {
    case FlashTool::kStFlash:
      return QObject::tr("ST-LINK over SWD");
    case FlashTool::kOpenOcd:
      return QObject::tr("ST-LINK over SWD, .elf or .bin");
    case FlashTool::kDfuUtil:
      return QObject::tr("ROM DFU bootloader over USB");
  }
  return {};
}

QString toolHowTo(FlashTool t) {
  switch (t) {
    case FlashTool::kStFlash:
      return QObject::tr(
          "Connect the Discovery board's mini-USB (CN1, the ST-LINK). st-flash writes the .bin "
          "at 0x08000000, always verifies, and resets the board when asked.");
    case FlashTool::kOpenOcd:
      return QObject::tr(
          "Connect the Discovery board's mini-USB (CN1, the ST-LINK). openocd writes the .elf "
          "(or the .bin at 0x08000000), verifies and resets when asked.");
    case FlashTool::kDfuUtil:
      return QObject::tr(
          "Set BOOT0 high (jumper BOOT0 to VDD), connect the micro-USB OTG port (CN5) and press "
          "RESET. dfu-util writes the .bin; verify reads the flash back. Afterwards set BOOT0 "
          "low and press RESET to run the image (the bootloader cannot reset into it).");
  }
  return {};
}

QString kib(qint64 bytes) {
  return QString::number(static_cast<double>(bytes) / 1024.0, 'f', 1);
}

}  // namespace

QStringList firmwareImageDirs() {
  QStringList dirs;
  const auto add = [&dirs](const QString& dir) {
    if (dir.isEmpty()) return;
    const QString clean = QDir::cleanPath(QDir(dir).absolutePath());
    if (!dirs.contains(clean) && QFileInfo(clean).isDir()) dirs << clean;
  };
  add(qEnvironmentVariable("MOTORLAB_FIRMWARE_DIR"));
  if (QCoreApplication::instance()) {
    add(QCoreApplication::applicationDirPath() + QLatin1Char('/') +
        QStringLiteral(MOTORLAB_FIRMWARE_INSTALL_REL));
  }
  for (const QString& d : QStandardPaths::locateAll(QStandardPaths::GenericDataLocation,
                                                    QStringLiteral("motorlab/firmware"),
                                                    QStandardPaths::LocateDirectory))
    add(d);
  add(QStringLiteral(MOTORLAB_FIRMWARE_BUILD_DIR));
  return dirs;
}

QString findFirmwareImage(const QString& fileName) {
  for (const QString& dir : firmwareImageDirs()) {
    const QFileInfo f(QDir(dir).filePath(fileName));
    if (f.isFile()) return f.absoluteFilePath();
  }
  return {};
}

FirmwarePage::FirmwarePage(LinkManager& links, QWidget* parent) : QWidget(parent), m_links(links) {
  auto* outer = new QVBoxLayout(this);
  auto* top = new QHBoxLayout;

  // --- Image -----------------------------------------------------------------------------
  auto* imageBox = new QGroupBox(tr("Image"), this);
  auto* imageForm = new QFormLayout(imageBox);
  m_image = new QComboBox(imageBox);
  m_image->setObjectName(QStringLiteral("imageCombo"));
  m_image->setSizeAdjustPolicy(QComboBox::AdjustToMinimumContentsLengthWithIcon);
  m_image->setMinimumContentsLength(40);
  m_image->setPlaceholderText(tr("no bundled image: choose a file"));
  m_image->setToolTip(
      tr("The STM32F407 Discovery image from the firmware build or the installation, or a "
         "file you chose"));
  m_browse = new QPushButton(tr("Browse…"), imageBox);
  m_browse->setObjectName(QStringLiteral("browseImageButton"));
  m_browse->setToolTip(tr("Choose a firmware file (.bin for every tool, .elf for openocd)"));
  auto* imageRow = new QHBoxLayout;
  imageRow->addWidget(m_image, 1);
  imageRow->addWidget(m_browse);
  imageForm->addRow(tr("Firmware:"), imageRow);
  m_imageInfo = new QLabel(imageBox);
  m_imageInfo->setObjectName(QStringLiteral("imageInfo"));
  m_imageInfo->setWordWrap(true);
  m_imageInfo->setAlignment(Qt::AlignLeft | Qt::AlignTop);
  m_imageInfo->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_imageInfo->setToolTip(tr("Path, size [KiB] and date of the chosen image"));
  imageForm->addRow(QString(), m_imageInfo);
  top->addWidget(imageBox, 1);

  // --- Tool ------------------------------------------------------------------------------
  auto* toolBox = new QGroupBox(tr("Flashing tool"), this);
  auto* toolForm = new QFormLayout(toolBox);
  m_tool = new QComboBox(toolBox);
  m_tool->setObjectName(QStringLiteral("toolCombo"));
  m_tool->setSizeAdjustPolicy(QComboBox::AdjustToMinimumContentsLengthWithIcon);
  m_tool->setMinimumContentsLength(36);
  for (FlashTool t : kTools) m_tool->addItem(Flasher::program(t), static_cast<int>(t));
  m_detect = new QPushButton(tr("Detect"), toolBox);
  m_detect->setObjectName(QStringLiteral("detectToolsButton"));
  m_detect->setToolTip(tr("Look for st-flash, openocd and dfu-util on PATH again"));
  auto* toolRow = new QHBoxLayout;
  toolRow->addWidget(m_tool, 1);
  toolRow->addWidget(m_detect);
  toolForm->addRow(tr("Tool:"), toolRow);
  m_detectStatus = new QLabel(toolBox);
  m_detectStatus->setObjectName(QStringLiteral("detectStatus"));
  m_detectStatus->setWordWrap(true);
  m_detectStatus->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_detectStatus->setToolTip(tr("What the last Detect found on PATH"));
  toolForm->addRow(QString(), m_detectStatus);
  m_toolInfo = new QLabel(toolBox);
  m_toolInfo->setObjectName(QStringLiteral("toolInfo"));
  m_toolInfo->setWordWrap(true);
  m_toolInfo->setAlignment(Qt::AlignLeft | Qt::AlignTop);
  m_toolInfo->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_toolInfo->setToolTip(tr("How to connect the board for this tool, and where the tool is"));
  toolForm->addRow(QString(), m_toolInfo);
  m_verify = new QCheckBox(tr("Verify"), toolBox);
  m_verify->setObjectName(QStringLiteral("verifyCheck"));
  m_verify->setChecked(true);
  m_reset = new QCheckBox(tr("Reset and run afterwards"), toolBox);
  m_reset->setObjectName(QStringLiteral("resetCheck"));
  m_reset->setChecked(true);
  auto* optionRow = new QHBoxLayout;
  optionRow->addWidget(m_verify);
  optionRow->addWidget(m_reset);
  optionRow->addStretch(1);
  toolForm->addRow(tr("Options:"), optionRow);
  top->addWidget(toolBox, 1);
  outer->addLayout(top);

  // --- Flash -----------------------------------------------------------------------------
  auto* flashBox = new QGroupBox(tr("Flash"), this);
  auto* flashLayout = new QVBoxLayout(flashBox);
  m_linkNotice = new QLabel(flashBox);
  m_linkNotice->setObjectName(QStringLiteral("linkNotice"));
  m_linkNotice->setWordWrap(true);
  m_linkNotice->setToolTip(
      tr("Flashing goes over USB (the ST-LINK, or the ROM bootloader in DFU mode), not over the "
         "serial link; the tool resets the board, so an open serial link to it is closed first "
         "(STOP sent)"));
  flashLayout->addWidget(m_linkNotice);
  auto* flashRow = new QHBoxLayout;
  m_flash = new QPushButton(tr("Flash"), flashBox);
  m_flash->setObjectName(QStringLiteral("flashButton"));
  m_flash->setToolTip(tr("Write the image to the board with the chosen tool"));
  m_cancel = new QPushButton(tr("Cancel"), flashBox);
  m_cancel->setObjectName(QStringLiteral("cancelFlashButton"));
  m_cancel->setToolTip(tr("Stop the tool now: the flash may then hold a partial image"));
  m_progress = new QProgressBar(flashBox);
  m_progress->setObjectName(QStringLiteral("flashProgress"));
  m_progress->setRange(0, 100);
  m_progress->setValue(0);
  m_progress->setFormat(QStringLiteral("%p %"));
  m_progress->setToolTip(tr("Progress of the whole job [%]: erase, write, verify, reset"));
  flashRow->addWidget(m_flash);
  flashRow->addWidget(m_cancel);
  flashRow->addWidget(m_progress, 1);
  flashLayout->addLayout(flashRow);
  m_status = new QLabel(flashBox);
  m_status->setObjectName(QStringLiteral("flashStatus"));
  m_status->setWordWrap(true);
  m_status->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_status->setToolTip(tr("The result, or what to do about a failure"));
  flashLayout->addWidget(m_status);
  m_log = new QPlainTextEdit(flashBox);
  m_log->setObjectName(QStringLiteral("flashLogView"));
  m_log->setReadOnly(true);
  m_log->setMaximumBlockCount(5000);
  m_log->setFont(QFontDatabase::systemFont(QFontDatabase::FixedFont));
  m_log->setPlaceholderText(tr("The tool's command line and output"));
  m_log->setToolTip(tr("The tool's command line and its output, as it arrives"));
  flashLayout->addWidget(m_log, 1);
  outer->addWidget(flashBox, 1);

  connect(m_image, qOverload<int>(&QComboBox::currentIndexChanged), this, [this](int) {
    updateImageInfo();
    // An .elf needs openocd: switch to it when it is there.
    if (isElf(imagePath()) && currentTool() != FlashTool::kOpenOcd &&
        !m_tools[slot(FlashTool::kOpenOcd)].path.isEmpty())
      selectTool(FlashTool::kOpenOcd);
    updateControls();
  });
  connect(m_browse, &QPushButton::clicked, this, [this] {
    const QString start = imagePath().isEmpty() ? QDir::homePath() : QFileInfo(imagePath()).path();
    const QString file = QFileDialog::getOpenFileName(
        this, tr("Firmware image"), start, tr("Firmware images (*.bin *.elf);;All files (*)"));
    if (!file.isEmpty()) setImagePath(file);
  });
  connect(m_tool, qOverload<int>(&QComboBox::currentIndexChanged), this, [this](int) {
    // The options each tool has: st-flash always verifies; the ROM bootloader cannot reset
    // into the new image.
    const FlashTool t = currentTool();
    m_verify->setChecked(true);
    m_reset->setChecked(t != FlashTool::kDfuUtil);
    updateToolItems();
    updateControls();
  });
  connect(m_detect, &QPushButton::clicked, this, &FirmwarePage::detectTools);
  connect(m_flash, &QPushButton::clicked, this, [this] { startFlash(); });
  connect(m_cancel, &QPushButton::clicked, this, &FirmwarePage::cancelFlash);
  m_eta = std::make_unique<ProgressEta>(m_progress);
  connect(&m_flasher, &Flasher::progress, this, [this](int percent, const QString& stage) {
    m_eta->update(percent / 100.0, stage);
  });
  connect(&m_flasher, &Flasher::logLine, m_log, &QPlainTextEdit::appendPlainText);
  connect(&m_flasher, &Flasher::finished, this, &FirmwarePage::onFlashFinished);
  connect(&m_links, &LinkManager::linkChanged, this, [this](app::DeviceLink*) {
    if (m_links.isOpen()) m_closedLink = false;  // the operator reconnected
    updateLinkNotice();
  });

  refreshImages();
  updateLinkNotice();
  detectTools();
  updateControls();
}

FirmwarePage::~FirmwarePage() {
  // The Flasher outlives the members its slots read and kills a running tool as it goes:
  // nothing of that may reach this half-destroyed page.
  m_flasher.disconnect();
  for (auto& p : m_probes) {
    if (!p) continue;
    p->disconnect(this);
    if (p->state() != QProcess::NotRunning) {
      p->kill();
      p->waitForFinished(1000);
    }
  }
}

// ---- Image -----------------------------------------------------------------------------

void FirmwarePage::refreshImages() {
  const QString keep = imagePath();
  QStringList chosen;  // files the operator chose stay in the list
  for (int i = 0; i < m_image->count(); ++i) {
    if (m_image->itemData(i, kChosenRole).toBool()) chosen << m_image->itemData(i).toString();
  }
  const QSignalBlocker block(m_image);
  m_image->clear();
  const QString buildDir = QDir::cleanPath(QStringLiteral(MOTORLAB_FIRMWARE_BUILD_DIR));
  for (const QString& dir : firmwareImageDirs()) {
    for (const char* name : {kBoardImageBin, kBoardImageElf}) {
      const QFileInfo f(QDir(dir).filePath(QString::fromLatin1(name)));
      if (!f.isFile()) continue;
      const QString where = dir == buildDir ? tr("firmware build") : tr("bundled");
      m_image->addItem(QStringLiteral("%1 (%2)").arg(f.fileName(), where), f.absoluteFilePath());
      m_image->setItemData(m_image->count() - 1, f.absoluteFilePath(), Qt::ToolTipRole);
    }
  }
  for (const QString& path : chosen) {
    if (m_image->findData(path) >= 0) continue;
    m_image->addItem(tr("%1 (chosen file)").arg(QFileInfo(path).fileName()), path);
    m_image->setItemData(m_image->count() - 1, path, Qt::ToolTipRole);
    m_image->setItemData(m_image->count() - 1, true, kChosenRole);
  }
  const int i = m_image->findData(keep);
  m_image->setCurrentIndex(i >= 0 ? i : (m_image->count() > 0 ? 0 : -1));
  updateImageInfo();
  updateControls();
}

void FirmwarePage::setImagePath(const QString& path) {
  const QString abs = QFileInfo(path).absoluteFilePath();
  int i = m_image->findData(abs);
  if (i < 0) {
    m_image->addItem(tr("%1 (chosen file)").arg(QFileInfo(abs).fileName()), abs);
    i = m_image->count() - 1;
    m_image->setItemData(i, abs, Qt::ToolTipRole);
    m_image->setItemData(i, true, kChosenRole);
  }
  m_image->setCurrentIndex(i);
  updateImageInfo();  // also when the index did not change (the file may have)
}

QString FirmwarePage::imagePath() const {
  return m_image->currentData().toString();
}

void FirmwarePage::updateImageInfo() {
  const QString path = imagePath();
  if (path.isEmpty()) {
    m_imageInfo->setText(
        tr("No bundled image found. Build it (cmake --preset firmware && cmake --build --preset "
           "firmware) or choose a file."));
    return;
  }
  const QFileInfo f(path);
  if (!f.isFile()) {
    m_imageInfo->setText(tr("%1: the file is not there (any more)").arg(path));
    return;
  }
  QString text =
      tr("%1\n%2 KiB, %3")
          .arg(path, kib(f.size()), f.lastModified().toString(QStringLiteral("yyyy-MM-dd HH:mm")));
  if (isElf(path)) text += tr("; an ELF file: only openocd writes it (the others take the .bin)");
  if (const QString problem = app::firmwareImageProblem(path); !problem.isEmpty())
    text += tr("\nNot flashed: %1.").arg(problem.mid(path.size() + 2));
  m_imageInfo->setText(text);
}

// ---- Tools -----------------------------------------------------------------------------

void FirmwarePage::detectTools() {
  m_detectStatus->setText(tr("Looking for st-flash, openocd and dfu-util on PATH…"));
  m_detect->setText(tr("Detecting…"));
  for (FlashTool t : kTools) {
    const std::size_t k = slot(t);
    if (auto& old = m_probes[k]) {
      old->disconnect(this);
      if (old->state() != QProcess::NotRunning) {
        old->kill();
        old->waitForFinished(1000);
      }
      old.reset();
    }
    m_tools[k] = ToolStatus{Flasher::findTool(t), QString(), false};
    if (m_tools[k].path.isEmpty()) continue;
    m_tools[k].detecting = true;
    auto p = std::make_unique<QProcess>();
    p->setProcessChannelMode(QProcess::MergedChannels);
    QProcess* raw = p.get();
    connect(raw, &QProcess::finished, this,
            [this, t](int code, QProcess::ExitStatus) { onVersionOutput(t, code); });
    connect(raw, &QProcess::errorOccurred, this, [this, t](QProcess::ProcessError e) {
      if (e == QProcess::FailedToStart) onVersionOutput(t, -1);
    });
    QTimer::singleShot(kVersionTimeoutMs, raw, [raw] {
      if (raw->state() != QProcess::NotRunning) raw->kill();  // finished() follows
    });
    m_probes[k] = std::move(p);
    raw->start(m_tools[k].path, {QStringLiteral("--version")});
  }
  updateToolItems();
  if (!isDetecting()) {
    pickDefaultTool();
    m_detect->setText(tr("Detect"));
    m_detectStatus->setText(tr("Detected %1.").arg(toolSummary()));
    emit toolsDetected();
  }
}

QString FirmwarePage::toolSummary() const {
  QStringList found, missing;
  for (FlashTool t : kTools) {
    const ToolStatus& s = m_tools[slot(t)];
    if (s.path.isEmpty()) {
      missing << Flasher::program(t);
    } else {
      found << (s.version.isEmpty() ? Flasher::program(t)
                                    : QStringLiteral("%1 %2").arg(Flasher::program(t), s.version));
    }
  }
  QString text = found.isEmpty() ? tr("no flashing tool") : found.join(QStringLiteral(", "));
  if (!missing.isEmpty()) text += tr("; not installed: %1").arg(missing.join(QStringLiteral(", ")));
  return text;
}

void FirmwarePage::onVersionOutput(FlashTool t, int /*exitCode*/) {
  ToolStatus& s = m_tools[slot(t)];
  if (!s.detecting) return;  // FailedToStart and finished may both arrive
  s.detecting = false;
  // "v1.7.0" (st-flash), "Open On-Chip Debugger 0.12.0" (openocd), "dfu-util 0.11".
  static const QRegularExpression version(
      QStringLiteral("(?:^|[\\s(])v?(\\d+\\.\\d+(?:\\.\\d+)?(?:[-+][0-9A-Za-z.+-]*)?)"));
  const QString out = QString::fromLocal8Bit(m_probes[slot(t)]->readAll());
  if (const auto m = version.match(out); m.hasMatch()) s.version = m.captured(1);
  updateToolItems();
  if (!isDetecting()) {
    pickDefaultTool();
    m_detect->setText(tr("Detect"));
    m_detectStatus->setText(tr("Detected %1.").arg(toolSummary()));
    updateControls();
    emit toolsDetected();
  }
}

bool FirmwarePage::isDetecting() const {
  for (const ToolStatus& s : m_tools) {
    if (s.detecting) return true;
  }
  return false;
}

FirmwarePage::ToolStatus FirmwarePage::toolStatus(FlashTool tool) const {
  return m_tools[slot(tool)];
}

void FirmwarePage::pickDefaultTool() {
  if (!m_tools[slot(currentTool())].path.isEmpty()) return;
  // st-flash first (it verifies by itself), openocd first for an .elf, dfu-util last (it
  // needs the BOOT0 jumper).
  const std::array<FlashTool, 3> order =
      isElf(imagePath()) ? std::array{FlashTool::kOpenOcd, FlashTool::kStFlash, FlashTool::kDfuUtil}
                         : kTools;
  for (FlashTool t : order) {
    if (selectTool(t)) return;
  }
}

bool FirmwarePage::selectTool(FlashTool tool) {
  if (m_tools[slot(tool)].path.isEmpty()) return false;
  m_tool->setCurrentIndex(m_tool->findData(static_cast<int>(tool)));
  return true;
}

FlashTool FirmwarePage::currentTool() const {
  return static_cast<FlashTool>(m_tool->currentData().toInt());
}

void FirmwarePage::updateToolItems() {
  auto* model = qobject_cast<QStandardItemModel*>(m_tool->model());
  for (FlashTool t : kTools) {
    const ToolStatus& s = m_tools[slot(t)];
    const int row = m_tool->findData(static_cast<int>(t));
    QString text = Flasher::program(t);
    QString tip;
    if (s.path.isEmpty()) {
      text += tr(" — not installed");
      tip = Flasher::message(FlashError::kToolMissing, t);
    } else {
      if (!s.version.isEmpty()) text += QLatin1Char(' ') + s.version;
      if (s.detecting) text += tr(" (checking…)");
      text += QStringLiteral(" — ") + toolRole(t);
      tip = s.path;
    }
    m_tool->setItemText(row, text);
    m_tool->setItemData(row, tip, Qt::ToolTipRole);
    if (model) {
      QStandardItem* item = model->item(row);
      const Qt::ItemFlags on = Qt::ItemIsEnabled | Qt::ItemIsSelectable;
      item->setFlags(s.path.isEmpty() ? item->flags() & ~on : item->flags() | on);
    }
  }
  const FlashTool t = currentTool();
  const ToolStatus& s = m_tools[slot(t)];
  bool any = false;
  for (const ToolStatus& o : m_tools) any = any || !o.path.isEmpty();
  if (!any) {
    m_toolInfo->setText(
        tr("No flashing tool found on PATH. Debian: apt install stlink-tools (or openocd, "
           "dfu-util)."));
  } else if (s.path.isEmpty()) {
    m_toolInfo->setText(Flasher::message(FlashError::kToolMissing, t));
  } else {
    m_toolInfo->setText(toolHowTo(t) + QLatin1Char('\n') + s.path);
  }
}

// ---- Flashing --------------------------------------------------------------------------

bool FirmwarePage::startFlash(QString* error) {
  const auto refuse = [&](const QString& message) {
    showStatus(false, message);
    if (error) *error = message;
    return false;
  };
  if (isFlashing()) return refuse(tr("a flashing job is already running"));
  const FlashTool tool = currentTool();
  const QString image = imagePath();
  // The Flasher checks these too; checked here first so that a request that cannot start
  // does not close the serial link for nothing.
  if (image.isEmpty()) return refuse(tr("choose a firmware image first"));
  const QFileInfo f(image);
  if (!f.isFile() || f.size() == 0)
    return refuse(Flasher::message(FlashError::kImageMissing, tool) + QStringLiteral(": ") + image);
  if (const QString problem = app::firmwareImageProblem(image); !problem.isEmpty())
    return refuse(problem);
  if (Flasher::findTool(tool).isEmpty())
    return refuse(Flasher::message(FlashError::kToolMissing, tool));
  if (isElf(image) && tool != FlashTool::kOpenOcd)
    return refuse(tr("%1 writes raw binaries: choose the .bin, or openocd for the .elf")
                      .arg(Flasher::program(tool)));

  m_log->clear();
  if (m_links.kind() == LinkManager::Kind::Serial && m_links.isOpen()) {
    const QString port = m_links.link()->description();
    m_links.emergencyStop();  // the motor stops before the board goes away
    m_links.disconnectLink();
    m_closedLink = true;
    m_log->appendPlainText(tr("# closed the serial link (%1) before flashing").arg(port));
  }
  app::FlashRequest request;
  request.tool = tool;
  request.image = image;
  request.verify = m_verify->isChecked();
  request.reset = m_reset->isChecked();
  m_eta->start();
  if (!m_flasher.start(request)) {
    updateLinkNotice();
    return refuse(m_flasher.errorString());
  }
  m_status->setStyleSheet(QString());
  m_status->setText(tr("Flashing %1 with %2…").arg(f.fileName(), Flasher::program(tool)));
  updateLinkNotice();
  updateControls();
  return true;
}

void FirmwarePage::cancelFlash() {
  m_flasher.cancel();
}

bool FirmwarePage::isFlashing() const {
  return m_flasher.isRunning();
}

void FirmwarePage::onFlashFinished(bool ok, const QString& message) {
  // A failed dfu-util verify has read everything back (100 %): the bar must still say failed.
  m_eta->finish(ok ? tr("done") : tr("failed"), ok);
  showStatus(ok, message);
  updateLinkNotice();
  updateControls();
  emit flashFinished(ok, message);
}

void FirmwarePage::showStatus(bool ok, const QString& text) {
  // Mid-tone colours: readable on the light and the dark palette.
  m_status->setStyleSheet(ok ? QStringLiteral("color: rgb(40, 160, 70); font-weight: bold;")
                             : QStringLiteral("color: rgb(220, 60, 60); font-weight: bold;"));
  m_status->setText((ok ? tr("Done: ") : tr("Failed: ")) + text);
}

void FirmwarePage::updateLinkNotice() {
  if (m_links.kind() == LinkManager::Kind::Serial && m_links.isOpen()) {
    m_linkNotice->setText(
        tr("Flashing needs no serial link (the tool works over USB), but it resets the board: "
           "Flash stops the motor and closes the open serial link (%1) first; reconnect on the "
           "Connect page afterwards.")
            .arg(m_links.link()->description()));
  } else if (m_closedLink) {
    m_linkNotice->setText(
        tr("The serial link to the board was closed for flashing: reconnect on the Connect "
           "page when the board runs again."));
  } else if (m_links.isOpen()) {
    m_linkNotice->setText(tr("Flashing needs no serial link: the tool works over USB. The "
                             "connected %1 is not a board and is left alone.")
                              .arg(m_links.link()->description()));
  } else {
    m_linkNotice->setText(tr("Flashing needs no serial link: the tool talks to the board over "
                             "USB (the ST-LINK, or the ROM bootloader in DFU mode)."));
  }
}

void FirmwarePage::updateControls() {
  const bool busy = isFlashing();
  const bool installed = !m_tools[slot(currentTool())].path.isEmpty();
  m_image->setEnabled(!busy);
  m_browse->setEnabled(!busy);
  m_tool->setEnabled(!busy);
  m_detect->setEnabled(!busy);
  const FlashTool t = currentTool();
  m_verify->setEnabled(!busy && t != FlashTool::kStFlash);
  m_verify->setToolTip(t == FlashTool::kStFlash
                           ? tr("st-flash always verifies what it wrote")
                           : tr("Read the flash back and compare it with the image"));
  m_reset->setEnabled(!busy && t != FlashTool::kDfuUtil);
  m_reset->setToolTip(t == FlashTool::kDfuUtil
                          ? tr("The ROM bootloader cannot reset into the image: set BOOT0 low "
                               "and press RESET")
                          : tr("Reset the board after writing so that the new image runs"));
  m_flash->setEnabled(!busy && installed && !imagePath().isEmpty());
  m_flash->setToolTip(!installed ? Flasher::message(FlashError::kToolMissing, t)
                      : imagePath().isEmpty()
                          ? tr("Choose a firmware image first")
                          : tr("Write the image to the board with %1").arg(Flasher::program(t)));
  m_cancel->setEnabled(busy);
}

}  // namespace motorlab::ui

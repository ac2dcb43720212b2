#include "app/flash/flasher.hpp"

#include <QFile>
#include <QFileInfo>
#include <QRegularExpression>
#include <QStandardPaths>

namespace motorlab::app {

namespace {

// The ROM bootloader's DFU identity (AN2606: STM32F40x/41x, VID 0483 PID DF11).
const QString kDfuDevice = QStringLiteral("0483:df11");

int scaled(int from, int to, int percent) {
  return from + (to - from) * percent / 100;
}

}  // namespace

// ---- Output parsing ------------------------------------------------------------------------

void FlashOutputParser::fail(FlashError e, const QString& line) {
  if (error_ != FlashError::kNone) return;  // the first cause is the one to report
  error_ = e;
  detail_ = line.trimmed();
}

void FlashOutputParser::set(int percent, const QString& stage) {
  if (percent > percent_) percent_ = percent;
  stage_ = stage;
}

bool FlashOutputParser::feedLine(const QString& line) {
  const int before = percent_;
  const QString stageBefore = stage_;
  switch (tool_) {
    case FlashTool::kStFlash: {
      // stlink-tools 1.7: "INFO common.c: F4xx: 192 KiB SRAM, 1024 KiB flash in at least 16 KiB
      // pages.", "EraseFlash - Sector:0x1 Size:0x4000", "\r  2/ 3 pages written",
      // "Starting verification of write complete", "Flash written and verified! jolly good!".
      static const QRegularExpression chip(
          QStringLiteral("INFO common\\.c: (.+?): \\d+ KiB SRAM, (\\d+) KiB flash"));
      static const QRegularExpression pages(QStringLiteral("(\\d+)/\\s*(\\d+) pages written"));
      if (line.contains(QLatin1String("Couldn't find any ST-Link")) ||
          line.contains(QLatin1String("No ST-LINK"), Qt::CaseInsensitive)) {
        fail(FlashError::kNoProbe, line);
      } else if (line.contains(QLatin1String("Failed to connect to target")) ||
                 line.contains(QLatin1String("Failed to enter SWD mode"))) {
        fail(FlashError::kNoTarget, line);
      } else if (line.contains(QLatin1String("unknown chip id"), Qt::CaseInsensitive)) {
        fail(FlashError::kWrongTarget, line);
      } else if (const auto m = chip.match(line); m.hasMatch()) {
        if (!m.captured(1).startsWith(QLatin1String("F4")) || m.captured(2).toInt() < 1024) {
          fail(FlashError::kWrongTarget, line);
        }
        set(5, QStringLiteral("erasing"));
      } else if (line.contains(QLatin1String("EraseFlash - Sector"))) {
        ++erasedSectors_;
        set(5 + (erasedSectors_ < 6 ? erasedSectors_ * 5 : 30), QStringLiteral("erasing"));
      } else if (const auto p = pages.match(line); p.hasMatch() && p.captured(2).toInt() > 0) {
        set(35 + 55 * p.captured(1).toInt() / p.captured(2).toInt(), QStringLiteral("writing"));
      } else if (line.contains(QLatin1String("Starting verification"))) {
        set(90, QStringLiteral("verifying"));
      } else if (line.contains(QLatin1String("Verification of flash failed"))) {
        fail(FlashError::kVerifyFailed, line);
      } else if (line.contains(QLatin1String("written and verified"))) {
        verified_ = true;
        set(100, QStringLiteral("done"));
      }
      break;
    }
    case FlashTool::kOpenOcd: {
      // OpenOCD 0.12 "program": "** Programming Started **", "** Programming Finished **",
      // "** Verify Started **", "** Verified OK **" / "** Verify Failed **", "** Resetting
      // Target **". It prints no percentage, so the stages are the progress.
      if (line.contains(QLatin1String("open failed")) ||
          line.contains(QLatin1String("No ST-LINK"), Qt::CaseInsensitive) ||
          line.contains(QLatin1String("unable to find a matching CMSIS-DAP device"))) {
        fail(FlashError::kNoProbe, line);
      } else if (line.contains(QLatin1String("init mode failed")) ||
                 line.contains(QLatin1String("Target voltage may be too low"))) {
        fail(FlashError::kNoTarget, line);
      } else if (line.contains(QLatin1String("UNEXPECTED idcode")) ||
                 line.contains(QLatin1String("Cannot identify target as a STM32"))) {
        fail(FlashError::kWrongTarget, line);
      } else if (line.contains(QLatin1String("Cortex-M4"))) {
        set(5, QStringLiteral("connected"));
      } else if (line.contains(QLatin1String("** Programming Started **"))) {
        set(10, QStringLiteral("writing"));
      } else if (line.contains(QLatin1String("** Programming Finished **"))) {
        set(70, QStringLiteral("written"));
      } else if (line.contains(QLatin1String("** Verify Started **"))) {
        set(75, QStringLiteral("verifying"));
      } else if (line.contains(QLatin1String("** Verified OK **"))) {
        verified_ = true;
        set(95, QStringLiteral("verified"));
      } else if (line.contains(QLatin1String("** Verify Failed **")) ||
                 line.contains(QLatin1String("checksum mismatch"))) {
        fail(FlashError::kVerifyFailed, line);
      } else if (line.contains(QLatin1String("** Resetting Target **"))) {
        set(98, QStringLiteral("resetting"));
      } else if (line.contains(QLatin1String("** Programming Failed **"))) {
        fail(FlashError::kToolFailed, line);
      }
      break;
    }
    case FlashTool::kDfuUtil: {
      // dfu-util 0.11: "Erase   \t[=====     ]  40%        17408 bytes" redrawn with \r,
      // "Download\t[...] 100% ...", "Upload  \t[...] ...", "File downloaded successfully".
      static const QRegularExpression bar(
          QStringLiteral("^(Erase|Download|Upload)\\s*\\[[= ]*\\]\\s*(\\d+)%"));
      if (line.contains(QLatin1String("No DFU capable USB device available"))) {
        fail(FlashError::kNoProbe, line);
      } else if (line.contains(QLatin1String("not writeable")) ||
                 line.contains(QLatin1String("No valid DFU interface"))) {
        fail(FlashError::kWrongTarget, line);
      } else if (const auto m = bar.match(line.trimmed()); m.hasMatch()) {
        const int p = m.captured(2).toInt();
        const QString what = m.captured(1);
        if (what == QLatin1String("Erase"))
          set(p * 30 / 100, QStringLiteral("erasing"));
        else if (what == QLatin1String("Download"))
          set(30 + p * 70 / 100, QStringLiteral("writing"));
        else
          set(p, QStringLiteral("reading back"));
      }
      break;
    }
  }
  return percent_ != before || stage_ != stageBefore;
}

// ---- Flasher -----------------------------------------------------------------------------

Flasher::Flasher(QObject* parent) : QObject(parent) {}
Flasher::~Flasher() {
  if (isRunning()) {
    process_->kill();
    process_->waitForFinished(1000);
  }
}

QString Flasher::program(FlashTool tool) {
  switch (tool) {
    case FlashTool::kStFlash:
      return QStringLiteral("st-flash");
    case FlashTool::kOpenOcd:
      return QStringLiteral("openocd");
    case FlashTool::kDfuUtil:
      return QStringLiteral("dfu-util");
  }
  return {};
}

QString Flasher::findTool(FlashTool tool) {
  return QStandardPaths::findExecutable(program(tool));
}

QString Flasher::message(FlashError e, FlashTool tool, const QString& detail) {
  QString m;
  const bool dfu = tool == FlashTool::kDfuUtil;
  switch (e) {
    case FlashError::kNone:
      m = QStringLiteral("flashed");
      break;
    case FlashError::kToolMissing:
      m = QStringLiteral("%1 not found on PATH (Debian: apt install %2)")
              .arg(program(tool), tool == FlashTool::kStFlash   ? QStringLiteral("stlink-tools")
                                  : tool == FlashTool::kOpenOcd ? QStringLiteral("openocd")
                                                                : QStringLiteral("dfu-util"));
      break;
    case FlashError::kImageMissing:
      m = QStringLiteral("firmware image not found or empty");
      break;
    case FlashError::kNoProbe:
      m = dfu ? QStringLiteral(
                    "no STM32 in DFU mode: set BOOT0 high (jumper BOOT0 to VDD), "
                    "connect the micro-USB OTG port (CN5), press RESET")
              : QStringLiteral(
                    "no ST-LINK probe found: connect the Discovery board's mini-USB "
                    "(CN1) and check the udev rules (stlink-tools installs them)");
      break;
    case FlashError::kNoTarget:
      m = QStringLiteral(
          "the ST-LINK answers but the STM32 does not: check the board's power and "
          "the CN3 jumpers (both on for the on-board target), or retry holding RESET");
      break;
    case FlashError::kWrongTarget:
      m = QStringLiteral(
          "the connected MCU is not an STM32F407 (1 MiB flash): this image is for "
          "the STM32F4 Discovery board");
      break;
    case FlashError::kVerifyFailed:
      m = QStringLiteral(
          "verification failed: the flash does not read back as the image; the "
          "board is not safe to run: flash again, and if it repeats, erase the "
          "chip (flash read-out protection or a worn sector)");
      break;
    case FlashError::kToolFailed:
      m = QStringLiteral("%1 failed").arg(program(tool));
      break;
    case FlashError::kCancelled:
      m = QStringLiteral("cancelled: the flash may hold a partial image");
      break;
  }
  if (!detail.isEmpty()) m += QStringLiteral(" (%1: \"%2\")").arg(program(tool), detail);
  return m;
}

QString firmwareImageProblem(const QString& path) {
  QFile file(path);
  if (!file.open(QIODevice::ReadOnly)) return QStringLiteral("%1: cannot be read").arg(path);
  const QByteArray head = file.read(64);
  const auto u16 = [&](int at) {
    return static_cast<quint16>(static_cast<quint8>(head[at]) | static_cast<quint8>(head[at + 1]) << 8);
  };
  const auto u32 = [&](int at) { return static_cast<quint32>(u16(at)) | static_cast<quint32>(u16(at + 2)) << 16; };
  if (QFileInfo(path).suffix().compare(QLatin1String("elf"), Qt::CaseInsensitive) == 0) {
    if (head.size() < 20 || !head.startsWith("\x7f" "ELF"))
      return QStringLiteral("%1: not an ELF file (it does not start with the ELF header)").arg(path);
    constexpr quint16 kArm = 40;  // e_machine EM_ARM
    if (head[4] != 1 || u16(18) != kArm)
      return QStringLiteral("%1: an ELF file for another machine (%2-bit, e_machine %3), not the "
                            "STM32's 32-bit ARM")
          .arg(path)
          .arg(head[4] == 2 ? 64 : 32)
          .arg(u16(18));
    return {};
  }
  constexpr qint64 kFlashBytes = 1024 * 1024;  // STM32F407VG
  if (file.size() > kFlashBytes)
    return QStringLiteral("%1: %2 KiB, more than the STM32F407's 1024 KiB of flash")
        .arg(path)
        .arg(file.size() / 1024);
  const bool stackInRam = head.size() >= 8 && ((u32(0) > 0x20000000u && u32(0) <= 0x20020000u) ||
                                               (u32(0) > 0x10000000u && u32(0) <= 0x10010000u));
  const bool resetInFlash = head.size() >= 8 && (u32(4) & 1u) != 0 && u32(4) >= 0x08000000u &&
                            u32(4) < 0x08000000u + kFlashBytes;
  if (!stackInRam || !resetInFlash)
    return QStringLiteral("%1: not an STM32F4 firmware image: it does not start with a vector "
                          "table (stack pointer in RAM, reset address in flash at 0x08000000)")
        .arg(path);
  return {};
}

bool Flasher::start(const FlashRequest& request) {
  if (isRunning()) {
    errorString_ = QStringLiteral("a flashing job is already running");
    return false;
  }
  request_ = request;
  error_ = FlashError::kNone;
  errorString_.clear();
  log_.clear();
  commands_.clear();
  cancelled_ = false;
  toolPath_ = findTool(request.tool);
  if (toolPath_.isEmpty()) {
    error_ = FlashError::kToolMissing;
    errorString_ = message(error_, request.tool);
    return false;
  }
  const QFileInfo image(request.image);
  if (!image.isFile() || image.size() == 0) {
    error_ = FlashError::kImageMissing;
    errorString_ = message(error_, request.tool) + QStringLiteral(": ") + request.image;
    return false;
  }
  const bool elf = image.suffix().compare(QLatin1String("elf"), Qt::CaseInsensitive) == 0;
  if (elf && request.tool != FlashTool::kOpenOcd) {
    error_ = FlashError::kImageMissing;
    errorString_ = QStringLiteral("%1 writes raw binaries: use the .bin next to %2")
                       .arg(program(request.tool), image.fileName());
    return false;
  }
  const QString address = QStringLiteral("0x%1").arg(request.address, 8, 16, QLatin1Char('0'));
  steps_.clear();
  switch (request.tool) {
    case FlashTool::kStFlash: {
      QStringList a;
      if (request.reset) a << QStringLiteral("--reset");
      a << QStringLiteral("write") << image.absoluteFilePath() << address;
      steps_.push_back({a, 0, 100});
      break;
    }
    case FlashTool::kOpenOcd: {
      QString cmd = QStringLiteral("program {%1}").arg(image.absoluteFilePath());
      if (!elf) cmd += QLatin1Char(' ') + address;
      if (request.verify) cmd += QStringLiteral(" verify");
      if (request.reset) cmd += QStringLiteral(" reset");
      cmd += QStringLiteral(" exit");
      steps_.push_back(
          {{"-f", "interface/stlink.cfg", "-f", "target/stm32f4x.cfg", "-c", cmd}, 0, 100});
      break;
    }
    case FlashTool::kDfuUtil: {
      const QStringList device{"-a", "0", "-d", kDfuDevice};
      steps_.push_back({device + QStringList{"-s", address, "-D", image.absoluteFilePath()}, 0,
                        request.verify ? 80 : 100});
      if (request.verify) {
        scratch_ = std::make_unique<QTemporaryDir>();
        const QString readback = scratch_->filePath(QStringLiteral("readback.bin"));
        steps_.push_back(
            {device + QStringList{"-s", QStringLiteral("%1:%2").arg(address).arg(image.size()),
                                  "-U", readback},
             80, 100});
      }
      break;
    }
  }
  step_ = 0;
  runStep();
  return true;
}

void Flasher::runStep() {
  parser_ = std::make_unique<FlashOutputParser>(request_.tool);
  pending_.clear();
  process_ = std::make_unique<QProcess>();
  process_->setProcessChannelMode(QProcess::MergedChannels);
  connect(process_.get(), &QProcess::readyRead, this, &Flasher::onOutput);
  connect(process_.get(), &QProcess::finished, this, &Flasher::onFinished);
  connect(process_.get(), &QProcess::errorOccurred, this, [this](QProcess::ProcessError e) {
    if (e == QProcess::FailedToStart) finish(FlashError::kToolFailed, process_->errorString());
  });
  const Step& s = steps_[step_];
  commands_ << (program(request_.tool) + QLatin1Char(' ') + s.arguments.join(QLatin1Char(' ')));
  emit logLine(QStringLiteral("$ ") + commands_.back());
  process_->start(toolPath_, s.arguments);
}

void Flasher::onOutput() {
  pending_ += QString::fromLocal8Bit(process_->readAll());
  static const QRegularExpression eol(QStringLiteral("[\r\n]"));
  for (;;) {
    const qsizetype at = pending_.indexOf(eol);
    if (at < 0) break;
    const QString line = pending_.left(at);
    pending_.remove(0, at + 1);
    if (line.trimmed().isEmpty()) continue;
    log_ += line + QLatin1Char('\n');
    emit logLine(line);
    if (parser_->feedLine(line)) {
      const Step& s = steps_[step_];
      emit progress(scaled(s.percentFrom, s.percentTo, parser_->percent()), parser_->stage());
    }
  }
}

void Flasher::onFinished(int exitCode, QProcess::ExitStatus status) {
  if (!pending_.isEmpty()) {
    pending_ += QLatin1Char('\n');
    onOutput();
  }
  if (cancelled_) return finish(FlashError::kCancelled, {});
  if (parser_->error() != FlashError::kNone) return finish(parser_->error(), parser_->detail());
  if (status != QProcess::NormalExit || exitCode != 0) {
    return finish(FlashError::kToolFailed, QStringLiteral("exit code %1").arg(exitCode));
  }
  if (request_.tool == FlashTool::kOpenOcd && request_.verify && !parser_->verified()) {
    return finish(FlashError::kVerifyFailed, QStringLiteral("no \"Verified OK\" in the output"));
  }
  if (request_.tool == FlashTool::kStFlash && !parser_->verified()) {
    return finish(FlashError::kVerifyFailed,
                  QStringLiteral("no \"written and verified\" in the output"));
  }
  if (++step_ < steps_.size()) return runStep();
  if (request_.tool == FlashTool::kDfuUtil && request_.verify && !compareReadback()) return;
  finish(FlashError::kNone, {});
}

bool Flasher::compareReadback() {
  QFile image(request_.image);
  QFile readback(scratch_->filePath(QStringLiteral("readback.bin")));
  if (!image.open(QIODevice::ReadOnly) || !readback.open(QIODevice::ReadOnly)) {
    finish(FlashError::kVerifyFailed, QStringLiteral("no read-back file"));
    return false;
  }
  const QByteArray want = image.readAll();
  const QByteArray got = readback.readAll();
  qsizetype at = 0;
  while (at < want.size() && at < got.size() && want[at] == got[at]) ++at;
  if (at < want.size()) {
    finish(FlashError::kVerifyFailed,
           QStringLiteral("first difference at 0x%1")
               .arg(request_.address + static_cast<quint32>(at), 8, 16, QLatin1Char('0')));
    return false;
  }
  return true;
}

void Flasher::cancel() {
  if (!isRunning()) return;
  cancelled_ = true;
  process_->kill();
}

void Flasher::finish(FlashError e, const QString& detail) {
  error_ = e;
  QString text = message(e, request_.tool, detail);
  if (e == FlashError::kNone) {
    emit progress(100, QStringLiteral("done"));
    text = request_.tool == FlashTool::kDfuUtil
               ? QStringLiteral("flashed%1; set BOOT0 low and press RESET to run it")
                     .arg(request_.verify ? QStringLiteral(" and verified") : QString())
               : QStringLiteral("flashed%1%2")
                     .arg(request_.verify || request_.tool == FlashTool::kStFlash
                              ? QStringLiteral(" and verified")
                              : QString(),
                          request_.reset ? QStringLiteral("; the board was reset") : QString());
  } else {
    errorString_ = text;
  }
  emit finished(e == FlashError::kNone, text);
}

}  // namespace motorlab::app

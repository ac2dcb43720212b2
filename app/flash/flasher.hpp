// Flasher: writes a firmware image to the STM32F407 Discovery board with one of three tools
// behind one interface, with progress and verification, for the CLI now and the GUI's Firmware
// page later. The tools do the work; this class builds their command lines, follows their
// output, and turns their failures into messages an operator can act on.
//
//   st-flash (stlink-tools)  st-flash --reset write IMAGE.bin 0x08000000 (verifies by itself)
//   openocd                  -f interface/stlink.cfg -f target/stm32f4x.cfg
//                            -c "program IMAGE verify reset exit" (ELF, or .bin at 0x08000000)
//   dfu-util (ROM DfuSe)     -a 0 -d 0483:df11 -s 0x08000000 -D IMAGE.bin, then the flash is
//                            read back (-U) and compared; BOOT0 must go low again to run it
//
// Threading: lives in one thread (the caller's); the tools run as QProcess children and every
// signal is emitted from that thread. Nothing blocks.
#pragma once

#include <QObject>
#include <QProcess>
#include <QString>
#include <QStringList>
#include <QTemporaryDir>
#include <memory>
#include <vector>

namespace motorlab::app {

enum class FlashTool { kStFlash, kOpenOcd, kDfuUtil };

// What went wrong, as a value the GUI can branch on; message() has the words.
enum class FlashError {
  kNone,
  kToolMissing,   // the program is not on PATH
  kImageMissing,  // the image file does not exist or is empty
  kNoProbe,       // no ST-LINK (st-flash, openocd) or no device in DFU mode (dfu-util)
  kNoTarget,      // the probe is there but the MCU does not answer (power, SWD wiring)
  kWrongTarget,   // the MCU is not an STM32F4 with this flash layout
  kVerifyFailed,  // the flash does not read back as the image
  kToolFailed,    // any other non-zero exit
  kCancelled,
};

struct FlashRequest {
  FlashTool tool = FlashTool::kStFlash;
  QString image;                 // .bin (all tools) or .elf (openocd)
  quint32 address = 0x08000000;  // where a .bin goes (flash start, RM0090 §3.3)
  bool verify = true;            // st-flash always verifies; openocd/dfu-util on request
  bool reset = true;             // run the new image afterwards (not with the ROM bootloader)
};

// Follows one tool's output, line by line (carriage returns split lines too, as the tools
// redraw their progress bars with \r). Pure: tests feed it the real tools' output.
class FlashOutputParser {
 public:
  explicit FlashOutputParser(FlashTool tool) : tool_(tool) {}
  // Returns true when the line changed the progress or the stage.
  bool feedLine(const QString& line);
  int percent() const { return percent_; }  // 0..100 over the whole job
  QString stage() const { return stage_; }  // "connecting", "erasing", "writing", "verifying", ...
  FlashError error() const { return error_; }
  QString detail() const { return detail_; }  // the tool's own line that told the error
  bool verified() const { return verified_; }

 private:
  void fail(FlashError e, const QString& line);
  void set(int percent, const QString& stage);

  FlashTool tool_;
  int percent_ = 0;
  QString stage_ = QStringLiteral("connecting");
  FlashError error_ = FlashError::kNone;
  QString detail_;
  bool verified_ = false;
  int erasedSectors_ = 0;
};

// Why `path` is not an image for the Discovery board's STM32F407 (empty when it looks like
// one): an .elf must be a 32-bit ARM ELF file; a .bin, at most the 1 MiB of flash, must start
// with a Cortex-M vector table for flash at 0x08000000 (initial stack pointer in SRAM or CCM, a
// Thumb reset address in flash), so a text file or a picture is not written to the board.
// The Firmware page asks before it flashes; Flasher::start does not, so the fakes of the
// tools' tests flash any bytes.
QString firmwareImageProblem(const QString& path);

class Flasher : public QObject {
  Q_OBJECT

 public:
  explicit Flasher(QObject* parent = nullptr);
  ~Flasher() override;

  static QString program(FlashTool tool);   // "st-flash", "openocd", "dfu-util"
  static QString findTool(FlashTool tool);  // full path, empty when not on PATH
  // The message for an error; `detail` is the tool's line, appended when not empty.
  static QString message(FlashError e, FlashTool tool, const QString& detail = {});

  // Starts flashing; false (with error()/errorString()) when it cannot start.
  bool start(const FlashRequest& request);
  void cancel();
  bool isRunning() const { return process_ && process_->state() != QProcess::NotRunning; }
  FlashError error() const { return error_; }
  QString errorString() const { return errorString_; }
  QString log() const { return log_; }
  // The command lines run so far (program + arguments), for the log and the tests.
  const QStringList& commands() const { return commands_; }

 signals:
  void progress(int percent, const QString& stage);
  void logLine(const QString& line);
  void finished(bool ok, const QString& message);

 private:
  struct Step {
    QStringList arguments;
    int percentFrom = 0, percentTo = 100;  // the share of the job this step reports into
  };
  void runStep();
  void onOutput();
  void onFinished(int exitCode, QProcess::ExitStatus status);
  bool compareReadback();
  void finish(FlashError e, const QString& detail);

  FlashRequest request_;
  QString toolPath_;
  std::vector<Step> steps_;
  std::size_t step_ = 0;
  std::unique_ptr<QProcess> process_;
  std::unique_ptr<FlashOutputParser> parser_;
  std::unique_ptr<QTemporaryDir> scratch_;
  QString pending_;  // output not yet ended by \n or \r
  QString log_;
  QStringList commands_;
  FlashError error_ = FlashError::kNone;
  QString errorString_;
  bool cancelled_ = false;
};

}  // namespace motorlab::app

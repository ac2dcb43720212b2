// motorlab-sim: serves the simulated device (firmware/app on the host board, core/plant as the
// motor) on a pseudo-terminal in real time, so any serial program can connect to it: the GUI,
// motorlab-cli, minicom. Prints the terminal's path as its first line of output.
//
//   motorlab-sim [--plant PRESET.json] [--time-scale X]   (motorlab-sim --help: the options)
//
// At a time scale X above 1 the device's link timeout stretches by X: its clients do not know
// the scale and send their heartbeats by the wall clock.
//
// Ends on SIGINT/SIGTERM, or when stdin closes if --until-stdin-closes is given (tests use it
// so that a crashed test cannot leave a simulator behind).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <QString>
#include <QStringList>

#include "app/command_line/command_options.hpp"
#include "core/plant/preset_json.hpp"
#include "firmware/boards/host/host_board.hpp"

namespace {

volatile sig_atomic_t gStop = 0;
void onSignal(int) {
  gStop = 1;
}

using motorlab::app::cli::OptionSpec;

const motorlab::app::cli::CommandSpec kOptions{
    {},
    {},
    "Serves the simulated device (the firmware's own logic on the host board, with the "
    "nonlinear rig as its motor) on a pseudo-terminal and prints the terminal's path as the "
    "first line of output. Any serial program can connect to it.",
    {OptionSpec::text("plant", "FILE", "a plant preset (resources/plants/*.json)"),
     OptionSpec::number("time-scale", "X", "", "1", 0, 100,
                        "device time per wall-clock time (1 = real time)")
         .above(),
     OptionSpec::flag("until-stdin-closes", "end when standard input closes (tests use it)")}};

int usage(const QString& why) {
  std::fprintf(stderr, "motorlab-sim: %s\nsee motorlab-sim --help\n", qPrintable(why));
  return 64;  // EX_USAGE
}

}  // namespace

int main(int argc, char** argv) {
  QStringList args;
  for (int i = 1; i < argc; ++i) args << QString::fromLocal8Bit(argv[i]);
  const auto parsed = motorlab::app::cli::parseCommand(kOptions, args);
  switch (parsed.status) {
    case motorlab::app::cli::ParseResult::Status::kHelp:
      std::fputs(qPrintable(motorlab::app::cli::helpText("motorlab-sim", kOptions)), stdout);
      return 0;
    case motorlab::app::cli::ParseResult::Status::kError:
      return usage(parsed.error);
    case motorlab::app::cli::ParseResult::Status::kInternal:
      std::fprintf(stderr, "motorlab-sim: internal error: %s\n", qPrintable(parsed.error));
      return 70;  // EX_SOFTWARE
    case motorlab::app::cli::ParseResult::Status::kOk:
      break;
  }
  const std::string presetPath = parsed.options.text("plant").toStdString();
  const double timeScale = parsed.options.number("time-scale");
  const bool watchStdin = parsed.options.flag("until-stdin-closes");

  motorlab::firmware::SimulatedDevice sim("sim");
  if (!presetPath.empty()) {
    const auto preset = motorlab::plant::loadPreset(presetPath);
    if (!preset.ok()) {
      std::fprintf(stderr, "motorlab-sim: %s\n", preset.error().message.c_str());
      return 65;  // EX_DATAERR
    }
    for (const auto& w : preset->warnings) std::fprintf(stderr, "motorlab-sim: %s\n", w.c_str());
    if (const motorlab::Status s = sim.configurePlant(preset->params); !s.ok()) {
      std::fprintf(stderr, "motorlab-sim: %s: %s\n", presetPath.c_str(), s.message);
      return 65;
    }
  }

  const int master = posix_openpt(O_RDWR | O_NOCTTY);
  if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) {
    std::perror("motorlab-sim: cannot create a pseudo-terminal");
    return 71;  // EX_OSERR
  }
  const char* slavePath = ptsname(master);
  // Hold the slave open in raw mode: no echo, no line editing, and the master never sees EIO
  // while no client is connected. A client (QSerialPort) sets its own raw mode too.
  const int slave = open(slavePath, O_RDWR | O_NOCTTY);
  if (slave < 0) {
    std::perror("motorlab-sim: cannot open the pseudo-terminal");
    return 71;
  }
  termios tio{};
  tcgetattr(slave, &tio);
  cfmakeraw(&tio);
  tcsetattr(slave, TCSANOW, &tio);
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);

  std::printf("%s\n", slavePath);
  std::fflush(stdout);
  std::fprintf(stderr, "motorlab-sim: serving the simulated device on %s (time scale %.2f)\n",
               slavePath, timeScale);

  signal(SIGINT, onSignal);
  signal(SIGTERM, onSignal);
  signal(SIGPIPE, SIG_IGN);

  // The link's silence counts in wall time: a client's heartbeats keep wall-clock pace (100 ms)
  // whatever the time scale, so faster than real time the device's 300 ms timeout, and the most
  // device time one turn may run, stretch by the scale (slower, both keep their device time).
  const double stretch = std::max(1.0, timeScale);
  sim.device().setLinkTimeoutUs(static_cast<std::uint64_t>(
      static_cast<double>(motorlab::firmware::kLinkTimeoutUs) * stretch));
  // At most 100 ms of wall time per turn, a third of the link timeout (DevicePacer).
  motorlab::firmware::DevicePacer pacer(static_cast<std::uint64_t>(100000.0 * stretch));

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  std::uint8_t buffer[4096];
  std::vector<std::uint8_t> toClient;  // read from the board, not yet taken by the terminal
  constexpr auto kNobodyReads = std::chrono::milliseconds(250);
  auto lastTaken = Clock::now();
  while (gStop == 0) {
    // A turn per millisecond, or sooner when bytes arrive: they are stamped with the device
    // time at which they were read, and the device runs in 1 ms slices of its time.
    pollfd fds[2] = {{master, POLLIN, 0}, {STDIN_FILENO, POLLIN, 0}};
    poll(fds, watchStdin ? 2 : 1, 1);
    if (watchStdin && (fds[1].revents & (POLLIN | POLLHUP)) != 0) {
      if (read(STDIN_FILENO, buffer, sizeof buffer) <= 0) break;  // the parent went away
    }
    for (;;) {
      const ssize_t n = read(master, buffer, sizeof buffer);
      if (n <= 0) break;
      sim.board().hostWrite(buffer, static_cast<std::size_t>(n));
    }
    const double wallUs = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    pacer.runUntil(sim, wallUs * timeScale);
    // The terminal takes a few KB at a time: what it refuses waits on the board, as a UART's
    // bytes wait for the line, and a backlog beyond the board's queue is the device's to drop
    // and count (txDropped). Dropping it here lost a burst's answers, and the FAULT of the STOP
    // at its end, uncounted. Nothing taken for a while, nobody reads: drop, as a UART would.
    bool taken = false;
    for (;;) {
      if (toClient.empty()) {
        const std::size_t n = sim.board().hostRead(buffer, sizeof buffer);
        if (n == 0) break;
        toClient.assign(buffer, buffer + n);
      }
      const ssize_t n = write(master, toClient.data(), toClient.size());
      if (n <= 0) break;
      toClient.erase(toClient.begin(), toClient.begin() + n);
      taken = true;
    }
    const auto now = Clock::now();
    if (taken || toClient.empty()) {
      lastTaken = now;
    } else if (now - lastTaken > kNobodyReads) {
      toClient.clear();
      while (sim.board().hostRead(buffer, sizeof buffer) != 0) {
      }
    }
  }
  close(slave);
  close(master);
  return 0;
}

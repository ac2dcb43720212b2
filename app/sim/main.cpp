// motorlab-sim: serves the simulated device (firmware/app on the host board, core/plant as the
// motor) on a pseudo-terminal in real time, so any serial program can connect to it: the GUI,
// motorlab-cli, minicom. Prints the terminal's path as its first line of output.
//
//   motorlab-sim [--plant PRESET.json] [--time-scale X]
//
// Ends on SIGINT/SIGTERM, or when stdin closes if --until-stdin-closes is given (tests use it
// so that a crashed test cannot leave a simulator behind).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "core/plant/preset_json.hpp"
#include "firmware/boards/host/host_board.hpp"

namespace {

volatile sig_atomic_t gStop = 0;
void onSignal(int) { gStop = 1; }

int usage(const char* why) {
  std::fprintf(stderr,
               "motorlab-sim: %s\n"
               "usage: motorlab-sim [--plant PRESET.json] [--time-scale X] [--until-stdin-closes]\n",
               why);
  return 64;  // EX_USAGE
}

}  // namespace

int main(int argc, char** argv) {
  std::string presetPath;
  double timeScale = 1.0;
  bool watchStdin = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--plant" && i + 1 < argc) {
      presetPath = argv[++i];
    } else if (a == "--time-scale" && i + 1 < argc) {
      char* end = nullptr;
      timeScale = std::strtod(argv[++i], &end);
      if (end == argv[i] || *end != '\0' || !(timeScale > 0.0) || timeScale > 100.0) {
        return usage("--time-scale needs a number in (0, 100]");
      }
    } else if (a == "--until-stdin-closes") {
      watchStdin = true;
    } else if (a == "--help" || a == "-h") {
      return usage("serves the simulated device on a pseudo-terminal");
    } else {
      return usage(("unknown argument '" + a + "'").c_str());
    }
  }

  motorlab::firmware::SimulatedDevice sim("sim");
  if (!presetPath.empty()) {
    const auto preset = motorlab::plant::loadPreset(presetPath);
    if (!preset.ok()) {
      std::fprintf(stderr, "motorlab-sim: %s\n", preset.error().toString().c_str());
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

  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::microseconds(motorlab::firmware::kControlPeriodUs) / timeScale);
  auto next = Clock::now() + period;
  std::uint8_t buffer[4096];
  while (gStop == 0) {
    pollfd fds[2] = {{master, POLLIN, 0}, {STDIN_FILENO, POLLIN, 0}};
    const auto waitMs = std::chrono::duration_cast<std::chrono::milliseconds>(next - Clock::now()).count();
    poll(fds, watchStdin ? 2 : 1, static_cast<int>(std::max<long long>(0, std::min<long long>(waitMs, 5))));
    if (watchStdin && (fds[1].revents & (POLLIN | POLLHUP)) != 0) {
      if (read(STDIN_FILENO, buffer, sizeof buffer) <= 0) break;  // the parent went away
    }
    for (;;) {
      const ssize_t n = read(master, buffer, sizeof buffer);
      if (n <= 0) break;
      sim.board().hostWrite(buffer, static_cast<std::size_t>(n));
    }
    // At most 5 periods (100 ms of device time) per turn: after a stall the device must not
    // run ahead of the host's heartbeats, which only this loop reads. Lost time is not repaid.
    for (int caughtUp = 0; Clock::now() >= next; ++caughtUp) {
      if (caughtUp == 5) {
        next = Clock::now() + period;
        break;
      }
      sim.step();
      next += period;
    }
    for (;;) {
      const std::size_t n = sim.board().hostRead(buffer, sizeof buffer);
      if (n == 0) break;
      // A full terminal buffer (nobody reading) drops bytes, as a real UART would.
      if (write(master, buffer, n) < 0) break;
    }
  }
  close(slave);
  close(master);
  return 0;
}

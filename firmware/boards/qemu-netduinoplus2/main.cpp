// The QEMU image: the device logic on the netduinoplus2 board. The main loop polls the link
// whenever an interrupt brought work and runs the control step once per SysTick tick; between
// events the core sleeps (WFI), which keeps QEMU from spinning a host core.
#include "firmware/app/device.hpp"
#include "firmware/boards/qemu-netduinoplus2/qemu_board.hpp"
#include "firmware/boards/common/main_loop.hpp"

namespace {
motorlab::firmware::QemuBoard* g_board = nullptr;
}

extern "C" void SysTick_Handler() {
  g_board->onSysTick();
}
extern "C" void USART2_IRQHandler() {
  g_board->onUsart();
}
// The motor is simulated; a fault leaves nothing to switch off.
extern "C" void motorlab_fault_stop() {}

extern "C" [[noreturn]] void motorlab_main() {
  using namespace motorlab;
  static firmware::QemuBoard board;
  g_board = &board;
  board.start();
  static firmware::Device device(
      board, firmware::DeviceIdentity{protocol::Board::kQemuNetduinoplus2, MOTORLAB_GIT_HASH});
  firmware::runMainLoop(board, device);
}

// The STM32F407 Discovery image: the device logic on the real board. Same main loop as the QEMU
// image: poll the link whenever an interrupt brought work, one control step per TIM2 tick,
// sleep (WFI) in between.
#include "firmware/app/device.hpp"
#include "firmware/boards/stm32f407-disco/disco_board.hpp"
#include "firmware/boards/common/main_loop.hpp"

namespace {
motorlab::firmware::DiscoBoard* g_board = nullptr;
}

extern "C" void TIM2_IRQHandler() {
  g_board->onTick();
}
extern "C" void USART2_IRQHandler() {
  g_board->onUsart();
}
extern "C" void DMA2_Stream0_IRQHandler() {
  g_board->onSenseDma();
}
extern "C" void motorlab_fault_stop() {
  motorlab::firmware::DiscoBoard::faultStop();
}

extern "C" [[noreturn]] void motorlab_main() {
  using namespace motorlab;
  static firmware::DiscoBoard board;
  g_board = &board;
  board.start();
  static firmware::Device device(
      board, firmware::DeviceIdentity{protocol::Board::kStm32f407Disco, MOTORLAB_GIT_HASH});
  firmware::runMainLoop(board, device);
}

# Firmware in the loop: the QEMU image under qemu-system-arm, driven over a pty by SerialLink.
# The image is built by the firmware preset (a separate cross build), so its path is a cache
# variable here; tools/test.sh builds the firmware preset before running the host tests. The
# test skips when the image or qemu-system-arm is missing.
set(MOTORLAB_QEMU_IMAGE "${PROJECT_SOURCE_DIR}/build/firmware/firmware/motorlab-fw-qemu.elf"
    CACHE FILEPATH "QEMU firmware image for tests/e2e (built by the firmware preset)")
set(MOTORLAB_DISCO_IMAGE "${PROJECT_SOURCE_DIR}/build/firmware/firmware/motorlab-fw-stm32f407.elf"
    CACHE FILEPATH "Discovery firmware image, run in QEMU by tests/e2e (built by the firmware preset)")

find_package(Qt6 REQUIRED COMPONENTS Test SerialPort)

motorlab_add_qt_test(test_e2e_qemu_firmware motorlab_app test_qemu_firmware.cpp)
target_compile_definitions(test_e2e_qemu_firmware PRIVATE
                           MOTORLAB_QEMU_IMAGE_DEFAULT="${MOTORLAB_QEMU_IMAGE}")
# Real time: ~15 s. RUN_SERIAL: QEMU's real-time SysTick must not starve behind a parallel ctest.
set_tests_properties(test_e2e_qemu_firmware PROPERTIES TIMEOUT 120 RUN_SERIAL ON)

# The Discovery image itself (what is flashed) in QEMU: HELLO_ACK, 50 Hz telemetry, the latch,
# the link-loss stop. Real time: ~8 s.
motorlab_add_qt_test(test_e2e_qemu_disco motorlab_app test_qemu_disco.cpp)
target_compile_definitions(test_e2e_qemu_disco PRIVATE
                           MOTORLAB_DISCO_IMAGE_DEFAULT="${MOTORLAB_DISCO_IMAGE}")
set_tests_properties(test_e2e_qemu_disco PROPERTIES TIMEOUT 120 RUN_SERIAL ON)

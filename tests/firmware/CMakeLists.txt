motorlab_add_test(test_firmware_device SOURCES test_device.cpp LIBS motorlab_host_board)
# The safety state machine, the limits, the guarded period and the link-loss stop (docs/safety.md).
motorlab_add_test(test_firmware_device_safety SOURCES test_device_safety.cpp LIBS motorlab_host_board)

# The Discovery board's and the images' pure logic, built for the host.
motorlab_add_test(test_firmware_disco_logic SOURCES test_disco_logic.cpp)
target_include_directories(test_firmware_disco_logic PRIVATE "${PROJECT_SOURCE_DIR}")
motorlab_add_test(test_firmware_ring_buffer SOURCES test_ring_buffer.cpp)
target_include_directories(test_firmware_ring_buffer PRIVATE "${PROJECT_SOURCE_DIR}")
motorlab_add_test(test_firmware_float_to_int64 SOURCES test_float_to_int64.cpp
                  "${PROJECT_SOURCE_DIR}/firmware/boards/common/float_to_int64.cpp")
# The images' own sinf / cosf (newlib's reduction is 3 KiB of flash), against the host's libm.
motorlab_add_test(test_firmware_float_trig SOURCES test_float_trig.cpp)
target_include_directories(test_firmware_float_trig PRIVATE "${PROJECT_SOURCE_DIR}")
# The rig's geometry (SET_RIG): metres per count from the wheel radius and counts per revolution.
motorlab_add_test(test_firmware_device_rig SOURCES test_device_rig.cpp LIBS motorlab_host_board)

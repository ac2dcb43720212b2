# ui/ tests: QtTest, offscreen (QT_QPA_PLATFORM=offscreen), each a ctest entry.
find_package(Qt6 REQUIRED COMPONENTS Test Widgets)

motorlab_add_qt_test(test_ui_scope_buffers motorlab_ui test_scope_buffers.cpp)
motorlab_add_qt_test(test_ui_scope_widget motorlab_ui test_scope_widget.cpp)
motorlab_add_qt_test(test_ui_main_window motorlab_ui test_main_window.cpp)

# The Firmware page against fake st-flash / openocd / dfu-util, and a serial link to
# motorlab-sim that flashing closes.
motorlab_add_qt_test(test_ui_firmware_page motorlab_ui test_firmware_page.cpp)
add_dependencies(test_ui_firmware_page motorlab-sim)
target_compile_definitions(test_ui_firmware_page PRIVATE
                           MOTORLAB_SIM_EXE="$<TARGET_FILE:motorlab-sim>")

# The Connect page's rig geometry: a serial board (motorlab-sim on a pty) takes the operator's,
# the simulated device keeps its plant's, the settings keep it.
motorlab_add_qt_test(test_ui_connect_rig motorlab_ui test_connect_rig.cpp)
add_dependencies(test_ui_connect_rig motorlab-sim)
target_compile_definitions(test_ui_connect_rig PRIVATE MOTORLAB_SIM_EXE="$<TARGET_FILE:motorlab-sim>")

# "QEMU firmware" on the Connect page: the real image in qemu-system-arm, in real time
# (RUN_SERIAL: QEMU's SysTick must not starve behind a parallel ctest). Skips without QEMU.
motorlab_add_qt_test(test_ui_connect_qemu motorlab_ui test_connect_qemu.cpp)
set_tests_properties(test_ui_connect_qemu PROPERTIES TIMEOUT 120 RUN_SERIAL ON)

# The Control and Track pages on the simulated device, with a model identified in the test.
motorlab_add_qt_test(test_ui_control_page motorlab_ui test_control_page.cpp)
motorlab_add_qt_test(test_ui_track_page motorlab_ui test_track_page.cpp)

# The Experiment page on the simulated device (faster than real time, and at real time for
# the link-loss timing).
motorlab_add_qt_test(test_ui_experiment_page motorlab_ui test_experiment_page.cpp)

# The Identify page: fits in its worker thread on experiments the Experiment page records.
motorlab_add_qt_test(test_ui_identify_page motorlab_ui test_identify_page.cpp)
target_compile_definitions(test_ui_identify_page PRIVATE
                           MOTORLAB_EMPS_DIR="${PROJECT_SOURCE_DIR}/tests/data/emps")

# Every estimator from the GUI on the simulated device: the identification experiment's
# presets, the friction-aware fit on the Identify page, the Control page's combo, the Track
# page's current and friction runs; PNGs of the pages at 1280 x 800.
motorlab_add_qt_test(test_ui_estimator_fits motorlab_ui test_estimator_fits.cpp)

# The whole operator workflow in the main window on the simulated device (experiments, fit,
# design, upload, tracking, the session folder) and E-STOP from every page.
motorlab_add_qt_test(test_ui_workflow motorlab_ui test_workflow.cpp)
set_tests_properties(test_ui_workflow PROPERTIES TIMEOUT 600)

# The GUI's worker and motorlab-cli on the same data and settings report the same fit (one
# identification pipeline, app/workflow).
if(TARGET motorlab-cli)
  motorlab_add_qt_test(test_ui_identify_same_fit motorlab_ui test_identify_same_fit.cpp)
  add_dependencies(test_ui_identify_same_fit motorlab-cli)
  target_compile_definitions(test_ui_identify_same_fit PRIVATE
    MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>"
    MOTORLAB_EMPS_DIR="${PROJECT_SOURCE_DIR}/tests/data/emps")
endif()

# The main window at 1280 x 800: each page's outcome and primary buttons in view after its main
# action, nothing clipped.
motorlab_add_qt_test(test_ui_layout motorlab_ui test_layout.cpp)

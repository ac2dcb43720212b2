find_package(Qt6 REQUIRED COMPONENTS Test)
motorlab_add_qt_test(test_app_sim_link motorlab_app test_sim_link.cpp)

motorlab_add_qt_test(test_app_rig_preview motorlab_app test_rig_preview.cpp)
motorlab_add_qt_test(test_app_command_options motorlab_command_options test_command_options.cpp)

# Each JSON file format's reader against its old version's fixture and bad files.
if(TARGET motorlab_ident)
  motorlab_add_qt_test(test_app_file_formats motorlab_app test_file_formats.cpp)
  target_link_libraries(test_app_file_formats PRIVATE motorlab_ident motorlab_plant_preset)
  target_compile_definitions(test_app_file_formats PRIVATE MOTORLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

motorlab_add_qt_test(test_app_serial_pty motorlab_app test_serial_pty.cpp)
add_dependencies(test_app_serial_pty motorlab-sim)
target_compile_definitions(test_app_serial_pty PRIVATE
                           MOTORLAB_SIM_EXE="$<TARGET_FILE:motorlab-sim>")

# A client written by a stranger from core/protocol/README.md alone (python3, stdlib), against
# motorlab-sim on its pty: every command, the latch, link loss, framing, repeats (about 17 s).
add_test(NAME test_app_foreign_client
         COMMAND "${MOTORLAB_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/foreign_client.py"
                 "$<TARGET_FILE:motorlab-sim>")
set_tests_properties(test_app_foreign_client PROPERTIES TIMEOUT 60)

if(TARGET motorlab_ident)
  motorlab_add_qt_test(test_app_runs motorlab_app test_runs.cpp)
  target_link_libraries(test_app_runs PRIVATE motorlab_ident motorlab_workflow)
endif()

# E-STOP injected after every command of a run's configuration, 120 interleavings on SimLink.
motorlab_add_qt_test(test_app_estop_race motorlab_app test_estop_race.cpp)

# The flasher against fake st-flash / openocd / dfu-util scripts (no hardware, no real tools).
motorlab_add_qt_test(test_app_flasher motorlab_flash test_flasher.cpp)

if(TARGET motorlab-cli)
  motorlab_add_qt_test(test_app_cli motorlab_app test_cli.cpp)
  add_dependencies(test_app_cli motorlab-cli motorlab-sim golden_core)
  target_include_directories(test_app_cli PRIVATE "${PROJECT_BINARY_DIR}/tests/core")
  target_compile_definitions(test_app_cli PRIVATE MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>"
                             MOTORLAB_SIM_EXE="$<TARGET_FILE:motorlab-sim>"
                             MOTORLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # identify and validate on EMPS with the defaults, and their refusals and warnings.
  motorlab_add_qt_test(test_app_cli_identify motorlab_workflow test_cli_identify.cpp)
  add_dependencies(test_app_cli_identify motorlab-cli)
  target_compile_definitions(test_app_cli_identify PRIVATE MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>"
                             MOTORLAB_EMPS_DIR="${PROJECT_SOURCE_DIR}/tests/data/emps"
                             MOTORLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # design --spec on the rig's identified model: met with kalman and confirmed on the device,
  # what sensorless reaches, malformed specs refused (about 10 s).
  motorlab_add_qt_test(test_app_cli_tune motorlab_app test_cli_tune.cpp)
  add_dependencies(test_app_cli_tune motorlab-cli)
  target_compile_definitions(test_app_cli_tune PRIVATE MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>")
  # A device latched across CLI runs (motorlab-sim on a pty): cleared only with --clear-fault.
  motorlab_add_qt_test(test_app_cli_latch motorlab_app test_cli_latch.cpp)
  add_dependencies(test_app_cli_latch motorlab-cli motorlab-sim)
  target_compile_definitions(test_app_cli_latch PRIVATE MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>"
                             MOTORLAB_SIM_EXE="$<TARGET_FILE:motorlab-sim>")
  # The rig (SET_RIG) from the host: SimLink on a 0.05 m wheel and on cart_18v's sensors, the
  # sync, the CLI's options (about 15 s: a 6 s experiment in real time).
  motorlab_add_qt_test(test_app_rig_sync motorlab_workflow test_rig_sync.cpp)
  add_dependencies(test_app_rig_sync motorlab-cli)
  target_compile_definitions(test_app_rig_sync PRIVATE
                             MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>"
                             MOTORLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # experiment --excitation, identify --friction-data and track from the model file on the
  # heavy_load rig, against the preset's physics (golden/gen_rig_truth.py); about 20 s.
  motorlab_golden(golden_rig_truth.hpp golden/gen_rig_truth.py
                  "${PROJECT_SOURCE_DIR}/resources/plants/heavy_load.json")
  motorlab_add_qt_test(test_app_cli_friction_fit motorlab_app test_cli_friction_fit.cpp
                       "${CMAKE_CURRENT_BINARY_DIR}/golden_rig_truth.hpp")
  add_dependencies(test_app_cli_friction_fit motorlab-cli)
  target_include_directories(test_app_cli_friction_fit PRIVATE "${CMAKE_CURRENT_BINARY_DIR}")
  target_compile_definitions(test_app_cli_friction_fit PRIVATE
                             MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>"
                             MOTORLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  motorlab_add_qt_test(test_app_replicate motorlab_app test_replicate.cpp)
  add_dependencies(test_app_replicate motorlab-cli)
  target_compile_definitions(test_app_replicate PRIVATE
                             MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>")
endif()

# The QEMU firmware image as a DeviceLink (real time, ~10 s; RUN_SERIAL like tests/e2e so QEMU's
# real-time SysTick does not starve behind a parallel ctest). Skips when QEMU or the image is
# missing.
motorlab_add_qt_test(test_app_qemu_link motorlab_app test_qemu_link.cpp)
set_tests_properties(test_app_qemu_link PROPERTIES TIMEOUT 120 RUN_SERIAL ON)

# test_cli's info on QEMU; replicate's PNGs are decoded with QImage; replicate --device qemu
# against the simulated device runs as its own entry: real time (~2.5 min), RUN_SERIAL like the
# QEMU tests.
if(TARGET motorlab-cli)
  find_package(Qt6 REQUIRED COMPONENTS Gui)
  target_link_libraries(test_app_replicate PRIVATE Qt6::Gui)
  target_compile_definitions(test_app_cli PRIVATE
    MOTORLAB_QEMU_IMAGE_DEFAULT="${PROJECT_SOURCE_DIR}/build/firmware/firmware/motorlab-fw-qemu.elf")
  target_compile_definitions(test_app_replicate PRIVATE
    MOTORLAB_QEMU_IMAGE_DEFAULT="${PROJECT_SOURCE_DIR}/build/firmware/firmware/motorlab-fw-qemu.elf")
  add_test(NAME test_app_replicate_qemu
           COMMAND test_app_replicate replicateOnQemuAgreesWithTheSimulatedDevice)
  # LABELS realtime: ~140 s of QEMU's real time; tools/test.sh runs it in the release build only
  # (its host side is the workflow code every other test runs under the sanitizers).
  set_tests_properties(test_app_replicate_qemu PROPERTIES TIMEOUT 360 RUN_SERIAL ON LABELS realtime
                       ENVIRONMENT "QT_QPA_PLATFORM=offscreen;MOTORLAB_REPLICATE_QEMU=1")
endif()

# app/: the layer between the GUI and core, Qt Core only (no widgets): device links, and the
# executables that run without a GUI.
find_package(Qt6 6.2 REQUIRED COMPONENTS Core SerialPort)
set(CMAKE_AUTOMOC ON)

add_subdirectory(flash)

add_library(motorlab_app STATIC
  files/controller_file.cpp files/controller_file.hpp
  files/file_refusal.cpp files/file_refusal.hpp
  files/metrics_file.cpp files/metrics_file.hpp
  link/control_period.cpp link/control_period.hpp
  link/device_link.cpp link/device_link.hpp
  link/link_factory.cpp link/link_factory.hpp
  link/rig_sync.cpp link/rig_sync.hpp
  link/serial_link.cpp link/serial_link.hpp
  link/sim_link.cpp link/sim_link.hpp
  runner/run_recorder.cpp runner/run_recorder.hpp
  session/recording.cpp session/recording.hpp
  session/session.cpp session/session.hpp
  sim/host_board_client.hpp
  sim/rig_preview.cpp sim/rig_preview.hpp
)
target_include_directories(motorlab_app PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(motorlab_app PUBLIC Qt6::Core Qt6::SerialPort motorlab_host_board
                                           motorlab_core_host motorlab_json_file
                                    PRIVATE motorlab_warnings)
# The QEMU image as a device: the firmware preset's output is the default image.
target_sources(motorlab_app PRIVATE link/qemu_link.cpp link/qemu_link.hpp)
set_source_files_properties(link/qemu_link.cpp PROPERTIES COMPILE_DEFINITIONS
  "MOTORLAB_QEMU_IMAGE_BUILD=\"${PROJECT_SOURCE_DIR}/build/firmware/firmware/motorlab-fw-qemu.elf\"")

# Command-line options from one table per command (motorlab-cli, motorlab-sim).
add_library(motorlab_command_options STATIC command_line/command_options.cpp
                                            command_line/command_options.hpp)
target_include_directories(motorlab_command_options PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(motorlab_command_options PUBLIC Qt6::Core PRIVATE motorlab_warnings)

# The simulated device on a pseudo-terminal, in real time.
add_executable(motorlab-sim sim/main.cpp)
target_link_libraries(motorlab-sim PRIVATE motorlab_host_board motorlab_plant_preset
                                           motorlab_command_options motorlab_warnings)

# Headless closed-loop demonstration of the paper's model under the Table 1 MPC.
add_executable(motorlab-demo demo/main.cpp)
target_link_libraries(motorlab-demo PRIVATE motorlab_core_host motorlab_warnings)

# The workflow steps (they need the identification library) that the GUI and motorlab-cli
# (cli/) share.
if(TARGET motorlab_ident)
  add_library(motorlab_workflow STATIC workflow/workflow.cpp workflow/workflow.hpp
                                       workflow/design_preview.cpp workflow/design_preview.hpp
                                       workflow/tune_to_spec.cpp workflow/tune_to_spec.hpp
                                       workflow/recordings.cpp workflow/recordings.hpp
                                       workflow/estimator_fits.cpp workflow/estimator_fits.hpp
                                       workflow/csv_columns.cpp workflow/csv_columns.hpp)
  target_link_libraries(motorlab_workflow PUBLIC motorlab_app motorlab_ident motorlab_plant_preset
                                                 motorlab_sim
                                          PRIVATE motorlab_warnings)
endif()

# cmake --install: the command-line tools beside the GUI.
include(GNUInstallDirs)
install(TARGETS motorlab-sim RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")

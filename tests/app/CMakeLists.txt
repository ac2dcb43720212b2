find_package(Qt6 REQUIRED COMPONENTS Test)
motorlab_add_qt_test(test_app_sim_link motorlab_app test_sim_link.cpp)

motorlab_add_qt_test(test_app_serial_pty motorlab_app test_serial_pty.cpp)
add_dependencies(test_app_serial_pty motorlab-sim)
target_compile_definitions(test_app_serial_pty PRIVATE
                           MOTORLAB_SIM_EXE="$<TARGET_FILE:motorlab-sim>")

if(TARGET motorlab_ident)
  motorlab_add_qt_test(test_app_runs motorlab_app test_runs.cpp)
  target_link_libraries(test_app_runs PRIVATE motorlab_ident)
endif()

# The flasher against fake st-flash / openocd / dfu-util scripts (no hardware, no real tools).
motorlab_add_qt_test(test_app_flasher motorlab_flash test_flasher.cpp)

if(TARGET motorlab-cli)
  motorlab_add_qt_test(test_app_cli motorlab_app test_cli.cpp)
  add_dependencies(test_app_cli motorlab-cli)
  target_compile_definitions(test_app_cli PRIVATE MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>")
  motorlab_add_qt_test(test_app_replicate motorlab_app test_replicate.cpp)
  add_dependencies(test_app_replicate motorlab-cli)
  target_compile_definitions(test_app_replicate PRIVATE
                             MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>")
endif()

find_package(Qt6 REQUIRED COMPONENTS Test)

function(motorlab_add_qt_test name)
  add_executable(${name} ${ARGN})
  set_target_properties(${name} PROPERTIES AUTOMOC ON)
  target_link_libraries(${name} PRIVATE motorlab_app Qt6::Test motorlab_warnings)
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/tests")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen")
endfunction()

motorlab_add_qt_test(test_app_sim_link test_sim_link.cpp)

motorlab_add_qt_test(test_app_serial_pty test_serial_pty.cpp)
add_dependencies(test_app_serial_pty motorlab-sim)
target_compile_definitions(test_app_serial_pty PRIVATE
                           MOTORLAB_SIM_EXE="$<TARGET_FILE:motorlab-sim>")

if(TARGET motorlab_ident)
  motorlab_add_qt_test(test_app_runs test_runs.cpp)
  target_link_libraries(test_app_runs PRIVATE motorlab_ident)
endif()

# The flasher against fake st-flash / openocd / dfu-util scripts (no hardware, no real tools).
add_executable(test_app_flasher test_flasher.cpp)
set_target_properties(test_app_flasher PROPERTIES AUTOMOC ON)
target_link_libraries(test_app_flasher PRIVATE motorlab_flash Qt6::Test motorlab_warnings)
add_test(NAME test_app_flasher COMMAND test_app_flasher)

if(TARGET motorlab-cli)
  motorlab_add_qt_test(test_app_cli test_cli.cpp)
  add_dependencies(test_app_cli motorlab-cli)
  target_compile_definitions(test_app_cli PRIVATE MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>")
  motorlab_add_qt_test(test_app_replicate test_replicate.cpp)
  add_dependencies(test_app_replicate motorlab-cli)
  target_compile_definitions(test_app_replicate PRIVATE
                             MOTORLAB_CLI_EXE="$<TARGET_FILE:motorlab-cli>")
endif()

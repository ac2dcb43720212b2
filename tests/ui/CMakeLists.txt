# ui/ tests: QtTest, offscreen (QT_QPA_PLATFORM=offscreen), each a ctest entry.
find_package(Qt6 REQUIRED COMPONENTS Test Widgets)

function(motorlab_add_ui_test name)
  add_executable(${name} ${ARGN})
  set_target_properties(${name} PROPERTIES AUTOMOC ON)
  target_link_libraries(${name} PRIVATE motorlab_ui Qt6::Test motorlab_warnings)
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/tests")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen")
endfunction()

motorlab_add_ui_test(test_ui_scope_buffers test_scope_buffers.cpp)
motorlab_add_ui_test(test_ui_scope_widget test_scope_widget.cpp)
motorlab_add_ui_test(test_ui_main_window test_main_window.cpp)

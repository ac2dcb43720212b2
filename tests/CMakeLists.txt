find_package(GTest REQUIRED)
# Debian's python3 has numpy/scipy; a pyenv python3 earlier on PATH may not.
find_program(MOTORLAB_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)

# motorlab_add_test(NAME SOURCES... [LIBS ...]): one ctest entry per test binary.
function(motorlab_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main
                                        motorlab_warnings)
  target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_BINARY_DIR}")
  add_test(NAME ${name} COMMAND ${name} --gtest_brief=1)
endfunction()

# motorlab_add_qt_test(NAME LIBRARY SOURCES...): a QtTest binary against one of our Qt
# libraries, run offscreen as one ctest entry.
function(motorlab_add_qt_test name library)
  find_package(Qt6 REQUIRED COMPONENTS Test)
  add_executable(${name} ${ARGN})
  set_target_properties(${name} PROPERTIES AUTOMOC ON)
  target_link_libraries(${name} PRIVATE ${library} Qt6::Test motorlab_warnings)
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/tests")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen")
endfunction()

# motorlab_golden(OUT SCRIPT [DEPENDS...]): a header of golden values written at build time
# by a checked-in python3 + numpy/scipy script, so the values never come from our own code.
function(motorlab_golden out script)
  add_custom_command(
    OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/${out}"
    COMMAND "${MOTORLAB_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/${script}"
            "${CMAKE_CURRENT_BINARY_DIR}/${out}"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${script}" ${ARGN}
    COMMENT "golden values: ${script}")
endfunction()

# The layer rule (tools/check-layers.sh) holds, and the check catches each kind of back door.
add_test(NAME test_check_layers COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tools/test_check_layers.sh")

add_subdirectory(core)
add_subdirectory(firmware)
add_subdirectory(app)
add_subdirectory(e2e)
add_subdirectory(ui)
if(MOTORLAB_FUZZ)
  add_subdirectory(fuzz)
endif()
if(MOTORLAB_BUILD_BENCH)
  add_subdirectory(bench)
endif()

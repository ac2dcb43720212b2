cmake_minimum_required(VERSION 3.25)
project(MotorLab VERSION 0.1.0 DESCRIPTION "Sensorless MPC position control of a DC motor"
        LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MOTORLAB_BUILD_TESTS "Build the unit tests" ON)
option(MOTORLAB_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(MOTORLAB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MOTORLAB_FUZZ "Build the libFuzzer targets (clang only; tools/fuzz.sh runs them)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Eigen is header-only. Found by path so the cross build (whose find root is the ARM sysroot)
# uses the same Debian headers as the host.
find_path(EIGEN3_INCLUDE_DIR Eigen/Core PATHS /usr/include/eigen3 NO_CMAKE_FIND_ROOT_PATH
          REQUIRED)
add_library(motorlab_eigen INTERFACE)
target_include_directories(motorlab_eigen SYSTEM INTERFACE "${EIGEN3_INCLUDE_DIR}")

# Warnings for our own code; -Werror only where we control every line.
add_library(motorlab_warnings INTERFACE)
target_compile_options(motorlab_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                   -Wconversion -Wno-sign-conversion)

if(MOTORLAB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(core)
add_subdirectory(firmware)

if(NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(app)
  add_subdirectory(ui)
  add_subdirectory(cli)
  if(MOTORLAB_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
  endif()
endif()

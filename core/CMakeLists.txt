# The portable core: C++20 + Eigen, no Qt, no exceptions. One static library that the host
# (double, design previews) and the Cortex-M4F firmware (float) both build.
add_library(motorlab_core STATIC
  common/status.cpp
  estimate/instantiate.cpp
  mpc/instantiate.cpp
  signal/prng.cpp
  signal/excitation.cpp
)
target_include_directories(motorlab_core PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(motorlab_core PUBLIC motorlab_eigen PRIVATE motorlab_warnings)
if(CMAKE_CROSSCOMPILING)
  # Any heap use inside Eigen becomes a hard error on the device; double instantiations that
  # only the host needs are left out (MOTORLAB_DEVICE_BUILD).
  target_compile_definitions(motorlab_core PUBLIC EIGEN_NO_MALLOC EIGEN_DONT_VECTORIZE
                                                  MOTORLAB_DEVICE_BUILD)
  # -O2 rather than the image's -Os: the control step runs 2.3x faster in QEMU for ~5 KiB of
  # flash (BENCHMARKS.md, Firmware).
  target_compile_options(motorlab_core PRIVATE -Werror=double-promotion -O2)
endif()

add_subdirectory(protocol)
add_subdirectory(plant)

if(NOT CMAKE_CROSSCOMPILING)
  # Host-only: dynamic sizes, double. The GUI, the CLI and the tests link it.
  add_library(motorlab_core_host STATIC model/analysis.cpp mpc/closed_loop.cpp signal/metrics.cpp)
  target_link_libraries(motorlab_core_host PUBLIC motorlab_core PRIVATE motorlab_warnings)
  # Strict reading of the JSON file formats over nlohmann-json (Debian nlohmann-json3-dev).
  find_package(nlohmann_json 3.10 REQUIRED)
  add_library(motorlab_json_file STATIC common/json_file.cpp common/json_file.hpp
                                        common/expected.hpp)
  target_link_libraries(motorlab_json_file PUBLIC motorlab_core nlohmann_json::nlohmann_json
                                           PRIVATE motorlab_warnings)
  add_subdirectory(ident)
  add_subdirectory(sim)
endif()

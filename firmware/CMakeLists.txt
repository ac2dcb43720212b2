# firmware/: the device logic (app/) over the board interface (hal/), and the boards.
# app/ is portable: it builds into the Cortex-M4F images and, with the host board, into the
# simulated device that the desktop and the tests use.
add_library(motorlab_device STATIC app/device.cpp)
target_include_directories(motorlab_device PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(motorlab_device PUBLIC motorlab_core PRIVATE motorlab_warnings)
if(CMAKE_CROSSCOMPILING)
  target_compile_options(motorlab_device PRIVATE -Werror=double-promotion)
endif()

if(NOT CMAKE_CROSSCOMPILING)
  add_library(motorlab_host_board STATIC boards/host/host_board.cpp)
  target_link_libraries(motorlab_host_board PUBLIC motorlab_device PRIVATE motorlab_warnings)
endif()

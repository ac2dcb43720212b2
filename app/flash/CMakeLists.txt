# The flasher (st-flash, openocd, dfu-util behind one interface), Qt Core only.
add_library(motorlab_flash STATIC flasher.cpp flasher.hpp)
set_target_properties(motorlab_flash PROPERTIES AUTOMOC ON)
target_include_directories(motorlab_flash PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(motorlab_flash PUBLIC Qt6::Core PRIVATE motorlab_warnings)

# app/: the layer between the GUI and core. For now the headless closed-loop demonstration;
# the Qt Core links, sessions and runners arrive with the device work.
add_executable(motorlab-demo demo/main.cpp)
target_link_libraries(motorlab-demo PRIVATE motorlab_core_host motorlab_warnings)

# Host-only strict JSON DOM (model files, plant presets, configs). No exceptions, no Qt.
add_library(motorlab_json STATIC json.cpp)
target_link_libraries(motorlab_json PUBLIC motorlab_core PRIVATE motorlab_warnings)

# The nonlinear rig simulator: header-only template (float on the device, double on the host);
# plant.cpp instantiates the float path inside the portable core.
target_sources(motorlab_core PRIVATE plant.cpp)

if(NOT CMAKE_CROSSCOMPILING)
  # Host-only JSON presets (resources/plants/*.json).
  add_library(motorlab_plant_preset STATIC preset_json.cpp)
  target_link_libraries(motorlab_plant_preset PUBLIC motorlab_core motorlab_json_file
                        PRIVATE motorlab_warnings)
endif()

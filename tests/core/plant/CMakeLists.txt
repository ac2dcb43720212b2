# tests for core/plant
motorlab_add_test(test_core_plant SOURCES test_plant.cpp test_sensing.cpp LIBS motorlab_plant_preset)
target_compile_definitions(test_core_plant PRIVATE
                           MOTORLAB_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources")

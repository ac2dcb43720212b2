# Issue 14's Must show on the host (core/sim): estimators on identified rigs, judged by the encoder.
motorlab_add_test(test_core_sim SOURCES test_rig_estimators.cpp LIBS motorlab_sim motorlab_plant_preset
                  motorlab_host_board)
target_compile_definitions(test_core_sim PRIVATE
                           MOTORLAB_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources")
target_compile_definitions(test_core_sim PRIVATE
                           MOTORLAB_TEST_PLANTS_DIR="${PROJECT_SOURCE_DIR}/tests/data/plants")

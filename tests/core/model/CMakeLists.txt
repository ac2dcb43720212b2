motorlab_add_test(test_core_model SOURCES test_model.cpp LIBS motorlab_core_host)
add_dependencies(test_core_model golden_core)
target_include_directories(test_core_model PRIVATE "${MOTORLAB_GOLDEN_CORE_DIR}")

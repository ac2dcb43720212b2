motorlab_add_test(test_core_signal SOURCES test_signal.cpp LIBS motorlab_core_host)
add_dependencies(test_core_signal golden_core)
target_include_directories(test_core_signal PRIVATE "${MOTORLAB_GOLDEN_CORE_DIR}")

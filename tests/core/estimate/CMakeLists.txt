motorlab_golden(golden_estimators.hpp golden_estimators.py)
motorlab_add_test(test_core_estimate
  SOURCES test_estimate.cpp test_friction_estimator.cpp test_current_estimator.cpp
    test_kalman_riccati.cpp "${CMAKE_CURRENT_BINARY_DIR}/golden_estimators.hpp"
  LIBS motorlab_core_host)
add_dependencies(test_core_estimate golden_core)
target_include_directories(test_core_estimate PRIVATE "${MOTORLAB_GOLDEN_CORE_DIR}")

# The estimators' correct/propagate under Eigen's malloc blocker (see tests/core/mpc); not in
# the sanitizer build, where the heap is ASan's and the check the same as in release.
if(NOT MOTORLAB_SANITIZE)
  motorlab_add_test(test_core_estimate_no_malloc SOURCES test_no_malloc.cpp LIBS motorlab_core_host)
  target_compile_definitions(test_core_estimate_no_malloc PRIVATE EIGEN_RUNTIME_NO_MALLOC)
  target_compile_options(test_core_estimate_no_malloc PRIVATE -UNDEBUG)
endif()

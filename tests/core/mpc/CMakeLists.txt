motorlab_add_test(test_core_mpc SOURCES test_mpc.cpp test_hildreth.cpp test_closed_loop.cpp
                  test_mpc_validation.cpp LIBS motorlab_core_host)
add_dependencies(test_core_mpc golden_core)
target_include_directories(test_core_mpc PRIVATE "${MOTORLAB_GOLDEN_CORE_DIR}")

# step() under Eigen's malloc blocker: the implementation is compiled here with
# EIGEN_RUNTIME_NO_MALLOC so any heap use inside Eigen fails the test. Release only: the check
# is the same under the sanitizers, and its 36 s compile there is a CI minute's share.
if(NOT MOTORLAB_SANITIZE)
  motorlab_add_test(test_core_mpc_no_malloc SOURCES test_no_malloc.cpp LIBS motorlab_core_host)
  target_compile_definitions(test_core_mpc_no_malloc PRIVATE EIGEN_RUNTIME_NO_MALLOC)
  # Eigen checks the blocker with eigen_assert, which NDEBUG would compile out.
  target_compile_options(test_core_mpc_no_malloc PRIVATE -UNDEBUG)
endif()

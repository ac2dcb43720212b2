# tests for core/ident
motorlab_golden(golden_filters.hpp golden_filters.py)
# The identification suite's data (both runs of every case and the manifest), simulated by a
# checked-in numpy/scipy script; the fast subset runs here, the whole suite in tests/bench/ident.
set(MOTORLAB_IDENT_SUITE_DIR "${CMAKE_CURRENT_BINARY_DIR}/suite" CACHE INTERNAL "")
add_custom_command(
  OUTPUT "${MOTORLAB_IDENT_SUITE_DIR}/manifest.csv"
  COMMAND "${MOTORLAB_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/gen_ident_suite.py"
          "${MOTORLAB_IDENT_SUITE_DIR}"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/gen_ident_suite.py"
  COMMENT "identification suite data: gen_ident_suite.py")
add_custom_target(ident_suite_data DEPENDS "${MOTORLAB_IDENT_SUITE_DIR}/manifest.csv")
motorlab_add_test(test_core_ident
  SOURCES test_dataset.cpp test_validate_export.cpp test_preprocess.cpp test_recovery.cpp test_emps.cpp
    test_suite.cpp test_kernels.cpp
    "${CMAKE_CURRENT_BINARY_DIR}/golden_filters.hpp"
  LIBS motorlab_ident motorlab_json_file)
add_dependencies(test_core_ident ident_suite_data)
target_compile_definitions(test_core_ident PRIVATE
  MOTORLAB_EMPS_DIR="${PROJECT_SOURCE_DIR}/tests/data/emps"
  MOTORLAB_IDENT_SUITE_DIR="${MOTORLAB_IDENT_SUITE_DIR}")

# Friction-aware identification and the armature's constants (issue 14).
motorlab_add_test(test_core_ident_friction SOURCES test_friction_fit.cpp LIBS motorlab_ident)
target_compile_definitions(test_core_ident_friction PRIVATE
  MOTORLAB_EMPS_DIR="${PROJECT_SOURCE_DIR}/tests/data/emps")

# tests for core/ident
motorlab_golden(golden_filters.hpp golden_filters.py)
motorlab_add_test(test_core_ident
  SOURCES test_dataset.cpp test_validate_export.cpp test_preprocess.cpp test_recovery.cpp test_emps.cpp
    "${CMAKE_CURRENT_BINARY_DIR}/golden_filters.hpp"
  LIBS motorlab_ident motorlab_json)
target_compile_definitions(test_core_ident PRIVATE
  MOTORLAB_EMPS_DIR="${PROJECT_SOURCE_DIR}/tests/data/emps")

# Friction-aware identification and the armature's constants (issue 14).
motorlab_add_test(test_core_ident_friction SOURCES test_friction_fit.cpp LIBS motorlab_ident)
target_compile_definitions(test_core_ident_friction PRIVATE
  MOTORLAB_EMPS_DIR="${PROJECT_SOURCE_DIR}/tests/data/emps")

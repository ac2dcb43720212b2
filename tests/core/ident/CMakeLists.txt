# tests for core/ident
motorlab_golden(golden_filters.hpp golden_filters.py)
motorlab_add_test(test_core_ident
  SOURCES test_dataset.cpp test_validate_export.cpp test_preprocess.cpp test_recovery.cpp test_emps.cpp
    "${CMAKE_CURRENT_BINARY_DIR}/golden_filters.hpp"
  LIBS motorlab_ident motorlab_json_file)
target_compile_definitions(test_core_ident PRIVATE
  MOTORLAB_EMPS_DIR="${PROJECT_SOURCE_DIR}/tests/data/emps")

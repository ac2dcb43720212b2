# tests for core/protocol
motorlab_golden(golden_frames.hpp golden_frames.py "${CMAKE_CURRENT_SOURCE_DIR}/wire_spec.py")
motorlab_add_test(test_core_protocol
  SOURCES test_protocol.cpp "${CMAKE_CURRENT_BINARY_DIR}/golden_frames.hpp"
  LIBS motorlab_core)

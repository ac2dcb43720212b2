# tests for core/protocol
motorlab_golden(golden_frames.hpp golden_frames.py)
motorlab_add_test(test_core_protocol
  SOURCES test_protocol.cpp "${CMAKE_CURRENT_BINARY_DIR}/golden_frames.hpp"
  LIBS motorlab_core)

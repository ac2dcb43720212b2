# tests for core/common/json
motorlab_add_test(test_core_json SOURCES test_json.cpp LIBS motorlab_json)

motorlab_add_bench(bench_device SOURCES bench_device.cpp LIBS motorlab_host_board)
target_include_directories(bench_device PRIVATE "${PROJECT_SOURCE_DIR}/tests")

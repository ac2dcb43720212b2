motorlab_add_bench(bench_device SOURCES bench_device.cpp LIBS motorlab_host_board)
target_include_directories(bench_device PRIVATE "${PROJECT_SOURCE_DIR}/tests")

# The QP's cost per Hildreth iteration on the Cortex-M4 code in QEMU (-icount), at the device's
# largest problem: the figures behind kDeviceMaxIterations. Run by tools/qemu-step-cost.sh.
add_executable(qemu_qp_cost qemu_qp_cost.cpp)
target_link_libraries(qemu_qp_cost PRIVATE motorlab_app motorlab_warnings)
target_include_directories(qemu_qp_cost PRIVATE "${PROJECT_SOURCE_DIR}/tests")

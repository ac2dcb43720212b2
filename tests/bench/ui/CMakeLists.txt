# GUI plotting benchmark: 1 kHz telemetry into the Monitor's four scopes. A plain executable
# (it measures a running event loop, not a function), run by hand; figures go to BENCHMARKS.md.
add_executable(bench_ui_scopes bench_scopes.cpp)
target_link_libraries(bench_ui_scopes PRIVATE motorlab_ui motorlab_warnings)

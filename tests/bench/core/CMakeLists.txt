motorlab_add_bench(bench_core SOURCES bench_core.cpp bench_estimator_steps.cpp bench_plant_sensing.cpp
                   LIBS motorlab_core_host)

# Issue 14's Must show in full (10-minute drifts on every rig): a report, not a benchmark timer.
add_executable(estimators_report estimators_report.cpp)
target_link_libraries(estimators_report PRIVATE motorlab_sim motorlab_plant_preset motorlab_warnings)
target_include_directories(estimators_report PRIVATE "${PROJECT_SOURCE_DIR}/tests/core/sim")
target_compile_definitions(estimators_report PRIVATE
                           MOTORLAB_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources")
# Issue 14's `current` bounds over 8 noise seeds per preset and under the mismatch (BENCHMARKS.md).
add_executable(current_seed_sweep current_seed_sweep.cpp)
target_link_libraries(current_seed_sweep PRIVATE motorlab_sim motorlab_plant_preset motorlab_warnings)
target_include_directories(current_seed_sweep PRIVATE "${PROJECT_SOURCE_DIR}/tests/core/sim")
target_compile_definitions(current_seed_sweep PRIVATE
                           MOTORLAB_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources")

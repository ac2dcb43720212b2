# benchmarks for core/ident
motorlab_add_bench(bench_ident SOURCES bench_ident.cpp LIBS motorlab_ident)
# The EMPS side-by-side with Octave's n4sid (tools/compare_octave_n4sid.sh); not a test.
add_executable(ident_compare ident_compare.cpp)
target_link_libraries(ident_compare PRIVATE motorlab_ident motorlab_warnings)
# The whole identification suite (the test command runs its fast subset); not a test.
add_executable(ident_suite ident_suite.cpp)
target_include_directories(ident_suite PRIVATE "${PROJECT_SOURCE_DIR}/tests/core/ident")
target_link_libraries(ident_suite PRIVATE motorlab_ident motorlab_warnings)
add_dependencies(ident_suite ident_suite_data)
target_compile_definitions(ident_suite PRIVATE MOTORLAB_IDENT_SUITE_DIR="${MOTORLAB_IDENT_SUITE_DIR}")
# The evidence behind BENCHMARKS.md's EMPS friction figure (Must show 6); not a test.
add_executable(emps_friction_report emps_friction_report.cpp)
target_link_libraries(emps_friction_report PRIVATE motorlab_ident motorlab_warnings)
target_compile_definitions(emps_friction_report PRIVATE
                           MOTORLAB_EMPS_DIR="${PROJECT_SOURCE_DIR}/tests/data/emps")

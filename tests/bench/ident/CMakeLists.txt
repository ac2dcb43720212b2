# benchmarks for core/ident
motorlab_add_bench(bench_ident SOURCES bench_ident.cpp LIBS motorlab_ident)
# The EMPS side-by-side with Octave's n4sid (tools/compare_octave_n4sid.sh); not a test.
add_executable(ident_compare ident_compare.cpp)
target_link_libraries(ident_compare PRIVATE motorlab_ident motorlab_warnings)

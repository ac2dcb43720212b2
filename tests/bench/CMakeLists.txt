find_package(benchmark REQUIRED)

# motorlab_add_bench(NAME SOURCES... [LIBS ...]): a Google Benchmark binary, not a ctest entry
# (benchmarks are run by hand or by tools/bench.sh and their figures go to BENCHMARKS.md).
function(motorlab_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark benchmark::benchmark_main)
endfunction()

add_subdirectory(core)
add_subdirectory(ident)
add_subdirectory(protocol)
add_subdirectory(firmware)
add_subdirectory(ui)
# tools/compare_octave.sh's C++ side: dumps the replication controller's QPs for Octave's qp.
if(TARGET motorlab_workflow)
  add_subdirectory(octave)
endif()

# Our side of tools/compare_octave.sh (identification and MPC QPs against GNU Octave's n4sid and
# qp on a replication folder); not a test. It runs the workflow's own identification.
add_executable(octave_compare_dump octave_compare_dump.cpp)
target_link_libraries(octave_compare_dump PRIVATE motorlab_workflow motorlab_warnings)

# Golden values for model, mpc, estimate and signal tests, from numpy/scipy at build time.
motorlab_golden(golden_core.hpp golden/gen_core_golden.py
                "${PROJECT_SOURCE_DIR}/resources/models/paper-eq1.json")
add_custom_target(golden_core DEPENDS "${CMAKE_CURRENT_BINARY_DIR}/golden_core.hpp")
set(MOTORLAB_GOLDEN_CORE_DIR "${CMAKE_CURRENT_BINARY_DIR}")

add_subdirectory(model)
add_subdirectory(mpc)
add_subdirectory(estimate)
add_subdirectory(signal)
add_subdirectory(protocol)
add_subdirectory(plant)
add_subdirectory(ident)
add_subdirectory(sim)

# Post-link check of a firmware image (firmware/CMakeLists.txt, motorlab_add_image):
#   cmake -DELF=... -DSIZE=arm-none-eabi-size -DNM=arm-none-eabi-nm -DFLASH_BUDGET=65536
#         -DRAM_BUDGET=32768 -P tools/check-image.cmake
# Prints arm-none-eabi-size; fails when flash (.isr_vector + .text + .ARM.exidx + .init_array +
# .data's load image) or RAM (.data + .bss + .stack) exceed the budget, or when the image links
# the heap or a soft-float double helper (the M4F's FPU is single precision).
execute_process(COMMAND "${SIZE}" "${ELF}" RESULT_VARIABLE rc)
execute_process(COMMAND "${SIZE}" -A "${ELF}" OUTPUT_VARIABLE sections RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "check-image: ${SIZE} failed on ${ELF}")
endif()
set(flash 0)
set(ram 0)
string(REPLACE "\n" ";" lines "${sections}")
foreach(line IN LISTS lines)
  if(line MATCHES "^(\\.[A-Za-z_.]+)[ \t]+([0-9]+)[ \t]+([0-9]+)")
    set(sec "${CMAKE_MATCH_1}")
    set(bytes "${CMAKE_MATCH_2}")
    if(sec MATCHES "^\\.(isr_vector|text|ARM\\.exidx|init_array|data)$")
      math(EXPR flash "${flash} + ${bytes}")
    endif()
    if(sec MATCHES "^\\.(data|bss|stack)$")
      math(EXPR ram "${ram} + ${bytes}")
    endif()
  endif()
endforeach()
get_filename_component(name "${ELF}" NAME)
message(STATUS "${name}: flash ${flash} / ${FLASH_BUDGET} bytes, RAM ${ram} / ${RAM_BUDGET} bytes (incl. stack)")
if(flash GREATER FLASH_BUDGET OR ram GREATER RAM_BUDGET)
  message(FATAL_ERROR "check-image: ${name} exceeds the firmware budget (DESIGN.md \"Budgets\")")
endif()

execute_process(COMMAND "${NM}" "${ELF}" OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
string(REGEX MATCHALL "[ \t][TtWU][ \t](malloc|free|calloc|realloc|_sbrk|_malloc_r|_free_r|__aeabi_d[a-z0-9]+|__aeabi_[fuil]+2d|__aeabi_d2[a-z]+|__adddf3|__muldf3|__divdf3|__subdf3|__extendsfdf2|__truncdfsf2)\n" bad "${symbols}")
if(bad)
  string(REPLACE "\n" "" bad "${bad}")
  message(FATAL_ERROR "check-image: ${name} links forbidden symbols:${bad}")
endif()
message(STATUS "${name}: no heap, no soft-float double helpers")

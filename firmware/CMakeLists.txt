# firmware/: the device logic (app/) over the board interface (hal/), and the boards.
# app/ is portable: it builds into the Cortex-M4F images and, with the host board, into the
# simulated device that the desktop and the tests use.
add_library(motorlab_device STATIC app/device.cpp)
target_include_directories(motorlab_device PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(motorlab_device PUBLIC motorlab_core PRIVATE motorlab_warnings)
if(CMAKE_CROSSCOMPILING)
  target_compile_options(motorlab_device PRIVATE -Werror=double-promotion -O2)  # as core/
endif()

if(NOT CMAKE_CROSSCOMPILING)
  add_library(motorlab_host_board STATIC boards/host/host_board.cpp)
  target_link_libraries(motorlab_host_board PUBLIC motorlab_device PRIVATE motorlab_warnings)
endif()

if(CMAKE_CROSSCOMPILING)
  # The images: the device logic + one board + the shared start-up code and linker script.
  # Every image is checked after the link (tools/check-image.cmake): arm-none-eabi-size is
  # printed, flash <= 64 KiB and RAM <= 32 KiB (DESIGN.md "Budgets"), and no heap or soft-float
  # double helper may be linked. --wrap turns any reference to the allocator into an undefined
  # __wrap_ symbol, so an image that would use the heap does not even link.
  # The budgets are DESIGN.md's, deliberately not cache options: an image that does not fit is
  # a finding to report, not a limit to raise on the command line.
  set(MOTORLAB_FLASH_BUDGET 65536)  # [bytes] .isr_vector + .text + .ARM.exidx + .init_array + .data
  set(MOTORLAB_RAM_BUDGET 32768)    # [bytes] .data + .bss + .stack
  # HELLO_ACK carries 8 characters of the hash (protocol::kGitHashSize).
  execute_process(COMMAND git rev-parse --short=8 HEAD WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
                  OUTPUT_VARIABLE MOTORLAB_GIT_HASH OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET)
  if(NOT MOTORLAB_GIT_HASH)
    set(MOTORLAB_GIT_HASH "unknown")
  endif()

  add_library(motorlab_board_common OBJECT boards/common/startup.cpp
                                           boards/common/float_to_int64.cpp
                                           boards/common/float_trig.cpp)
  target_include_directories(motorlab_board_common PUBLIC "${PROJECT_SOURCE_DIR}")
  target_link_libraries(motorlab_board_common PRIVATE motorlab_warnings)

  function(motorlab_add_image name)
    add_executable(${name} ${ARGN} $<TARGET_OBJECTS:motorlab_board_common>)
    set_target_properties(${name} PROPERTIES SUFFIX ".elf")
    target_link_libraries(${name} PRIVATE motorlab_device motorlab_warnings)
    target_compile_definitions(${name} PRIVATE MOTORLAB_GIT_HASH="${MOTORLAB_GIT_HASH}")
    target_compile_options(${name} PRIVATE -Werror=double-promotion)
    set(ld "${CMAKE_CURRENT_SOURCE_DIR}/boards/common/stm32f4.ld")
    target_link_options(${name} PRIVATE -nostartfiles "-T${ld}" "-Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map"
                        -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free,--wrap=_sbrk)
    set_property(TARGET ${name} APPEND PROPERTY LINK_DEPENDS "${ld}")
    add_custom_command(TARGET ${name} POST_BUILD
      COMMAND "${CMAKE_OBJCOPY}" -O binary "$<TARGET_FILE:${name}>" "$<TARGET_FILE_DIR:${name}>/${name}.bin"
      COMMAND "${CMAKE_COMMAND}" -DELF=$<TARGET_FILE:${name}> -DSIZE=${CMAKE_SIZE}
              -DNM=arm-none-eabi-nm -DFLASH_BUDGET=${MOTORLAB_FLASH_BUDGET}
              -DRAM_BUDGET=${MOTORLAB_RAM_BUDGET}
              -P "${PROJECT_SOURCE_DIR}/tools/check-image.cmake"
      VERBATIM)
  endfunction()

  motorlab_add_image(motorlab-fw-qemu boards/qemu-netduinoplus2/main.cpp
                     boards/qemu-netduinoplus2/qemu_board.cpp)
  motorlab_add_image(motorlab-fw-stm32f407 boards/stm32f407-disco/main.cpp
                     boards/stm32f407-disco/disco_board.cpp)
endif()

# libFuzzer targets (clang only): fuzz_decoder (protocol), fuzz_json_file (the JSON layer of the
# file formats, and the plant preset on it). Two ways in:
#   - from the main tree: if(MOTORLAB_FUZZ) add_subdirectory(fuzz) endif() in tests/CMakeLists.txt
#   - standalone, as tools/fuzz.sh does: cmake -S tests/fuzz -B build/fuzz -DCMAKE_CXX_COMPILER=clang++
cmake_minimum_required(VERSION 3.25)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(MotorLabFuzz LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  option(MOTORLAB_FUZZ "Build the libFuzzer targets (clang only)" ON)
endif()

get_filename_component(MOTORLAB_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)

if(MOTORLAB_FUZZ AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  find_program(MOTORLAB_FUZZ_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
  # Only the protocol sources the target needs (plus status.cpp), so no Eigen, no Qt.
  add_executable(fuzz_decoder
    fuzz_decoder.cpp
    "${MOTORLAB_ROOT}/core/protocol/frame.cpp"
    "${MOTORLAB_ROOT}/core/protocol/layout.cpp"
    "${MOTORLAB_ROOT}/core/protocol/messages.cpp"
    "${MOTORLAB_ROOT}/core/protocol/stream_decoder.cpp"
    "${MOTORLAB_ROOT}/core/common/status.cpp")
  target_include_directories(fuzz_decoder PRIVATE "${MOTORLAB_ROOT}")
  target_compile_options(fuzz_decoder PRIVATE -fsanitize=fuzzer,address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  target_link_options(fuzz_decoder PRIVATE -fsanitize=fuzzer,address,undefined)

  add_executable(fuzz_json_file fuzz_json_file.cpp
    "${MOTORLAB_ROOT}/core/common/json_file.cpp"
    "${MOTORLAB_ROOT}/core/plant/preset_json.cpp"
    "${MOTORLAB_ROOT}/core/common/status.cpp")
  target_include_directories(fuzz_json_file PRIVATE "${MOTORLAB_ROOT}")
  target_compile_options(fuzz_json_file PRIVATE -fsanitize=fuzzer,address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  target_link_options(fuzz_json_file PRIVATE -fsanitize=fuzzer,address,undefined)

  # Seed corpus: one file per message type and a few streams, written by a script.
  set(MOTORLAB_FUZZ_CORPUS "${CMAKE_CURRENT_BINARY_DIR}/corpus-seed")
  add_custom_command(
    OUTPUT "${MOTORLAB_FUZZ_CORPUS}/.stamp"
    COMMAND "${MOTORLAB_FUZZ_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/make_corpus.py"
            "${MOTORLAB_FUZZ_CORPUS}"
    COMMAND "${CMAKE_COMMAND}" -E touch "${MOTORLAB_FUZZ_CORPUS}/.stamp"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/make_corpus.py"
            "${MOTORLAB_ROOT}/tests/core/protocol/wire_spec.py"
    COMMENT "fuzz seed corpus")
  add_custom_target(fuzz_corpus DEPENDS "${MOTORLAB_FUZZ_CORPUS}/.stamp")
  add_dependencies(fuzz_decoder fuzz_corpus)
elseif(MOTORLAB_FUZZ)
  message(STATUS "MOTORLAB_FUZZ: skipped, libFuzzer needs clang (compiler is ${CMAKE_CXX_COMPILER_ID})")
endif()

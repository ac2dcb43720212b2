#!/usr/bin/env bash
# Bounded libFuzzer run of the protocol decoders (or of the JSON file layer).
#   tools/fuzz.sh [SECONDS=60] [extra libFuzzer flags...]
#   FUZZ_TARGET=fuzz_json_file tools/fuzz.sh 30
# Configures a clang build of tests/fuzz in build/fuzz, builds the target and its seed corpus,
# fuzzes for SECONDS, and exits non-zero on a crash, leak, sanitizer report or property
# violation (crash inputs land in build/fuzz/artifacts/).
set -euo pipefail

seconds="${1:-60}"
shift || true
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${root}/build/fuzz"
target="${FUZZ_TARGET:-fuzz_decoder}"
case "${target}" in
  fuzz_decoder) seeds="${build}/corpus-seed" ;;
  fuzz_json_file) seeds="${root}/tests/data/formats" ;;
  *) echo "fuzz.sh: unknown FUZZ_TARGET ${target} (fuzz_decoder, fuzz_json_file)" >&2; exit 2 ;;
esac

cmake -S "${root}/tests/fuzz" -B "${build}" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DMOTORLAB_FUZZ=ON >/dev/null
ninja -C "${build}" "${target}"

corpus="${build}/corpus-${target}"
mkdir -p "${corpus}" "${build}/artifacts"
# Working corpus first (grows across runs), seeds second (read only).
"${build}/${target}" -max_total_time="${seconds}" -max_len=1024 -timeout=10 \
  -print_final_stats=1 -artifact_prefix="${build}/artifacts/" "$@" \
  "${corpus}" "${seeds}"

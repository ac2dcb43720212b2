// libFuzzer target for the strict JSON layer every file format reads through
// (core/common/json_file) and for one whole format on top of it, the plant preset
// (core/plant/preset_json: versions 0 and 1, typed reads, ranges).
// Properties checked (a violation traps, which libFuzzer reports as a crash):
//   - nothing throws or crashes, whatever the bytes;
//   - an error always has a message;
//   - a preset that loads writes back to a text that loads to the same parameters.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/common/json_file.hpp"
#include "core/plant/preset_json.hpp"

namespace {

void require(bool condition) {
  if (!condition) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto doc = motorlab::json_file::parse(text);
  require(doc.ok() || !doc.error().message.empty());
  const auto preset = motorlab::plant::presetFromJson(text);
  require(preset.ok() || !preset.error().message.empty());
  if (preset.ok()) {
    const auto again = motorlab::plant::presetFromJson(motorlab::plant::presetToJson(preset.value()));
    require(again.ok());
    require(again->params.R == preset->params.R && again->params.seed == preset->params.seed &&
            again->params.countsPerRev == preset->params.countsPerRev);
  }
  return 0;
}

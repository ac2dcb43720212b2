// libFuzzer target for the strict JSON parser (host-only configs and presets).
// Properties: parsing never crashes; an accepted document writes out (pretty and compact) and
// parses back to an equal value; a rejected one has a 1-based line and column.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/common/json/json.hpp"

namespace json = motorlab::json;

namespace {
void require(bool condition) {
  if (!condition) __builtin_trap();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto doc = json::parse(text);
  if (!doc.ok()) {
    require(doc.error().line >= 1 && doc.error().column >= 1 && !doc.error().what.empty());
    return 0;
  }
  for (int indent : {2, -1}) {
    auto out = json::write(doc.value(), json::WriteOptions{indent});
    require(out.ok());  // parsed numbers are always finite
    auto back = json::parse(out.value());
    require(back.ok() && back.value() == doc.value());
  }
  return 0;
}

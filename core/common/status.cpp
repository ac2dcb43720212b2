#include "core/common/status.hpp"

namespace motorlab {

namespace {
constexpr const char* kNames[] = {
    "ok",         "invalid argument", "dimension mismatch", "not finite", "exceeds capacity",
    "infeasible bounds", "singular",   "not set up",         "no convergence", "unsupported",
    "parse error", "io error",        "cancelled",
};
static_assert(sizeof(kNames) / sizeof(kNames[0]) == static_cast<int>(ErrorCode::kCount),
              "every ErrorCode needs a name");
}  // namespace

const char* errorCodeName(ErrorCode code) {
  const auto i = static_cast<unsigned>(code);
  return i < static_cast<unsigned>(ErrorCode::kCount) ? kNames[i] : "unknown";
}

}  // namespace motorlab

// Errors as values for the portable core: no exceptions, no heap, no Qt.
// A Status carries a code and a message with static storage duration that names the
// offending parameter and why it is wrong, e.g. "mpc: Nc must not exceed Np".
//
// The device build (MOTORLAB_DEVICE_BUILD) keeps the code only: the device reports a refusal as
// its ErrorCode (a NACK's detail), never as text, and the messages' literals would cost some
// 3.5 KiB of its 64 KiB flash. Dropped in fail(), they are never emitted at all.
#pragma once

#include <cstdint>
#include <utility>

namespace motorlab {

enum class ErrorCode : std::uint8_t {
  kOk = 0,
  kInvalidArgument,   // a parameter outside its meaningful range (negative weight, R <= 0)
  kDimensionMismatch, // matrix sizes that do not fit together
  kNotFinite,         // NaN or inf in an input
  kExceedsCapacity,   // larger than a compile-time maximum
  kInfeasibleBounds,  // a lower bound above its upper bound
  kSingular,          // a matrix that must be inverted is (numerically) singular
  kNotSetUp,          // step() before a successful setup()
  kNoConvergence,     // an iterative method stopped without meeting its tolerance
  kUnsupported,       // a mathematically undefined request (d2c of a negative real pole)
  kParse,             // malformed text or binary input
  kIo,                // a file could not be read or written
  kCancelled,         // the caller asked to stop
  kCount
};

// Stable name of a code, for logs and tests. Defined in status.cpp.
const char* errorCodeName(ErrorCode code);

struct [[nodiscard]] Status {
  ErrorCode code = ErrorCode::kOk;
  const char* message = "";

  constexpr bool ok() const { return code == ErrorCode::kOk; }
  static constexpr Status success() { return {}; }
#ifdef MOTORLAB_DEVICE_BUILD
  static constexpr Status fail(ErrorCode c, const char*) { return {c, ""}; }
#else
  static constexpr Status fail(ErrorCode c, const char* what) { return {c, what}; }
#endif
};

// A value or an error. T must be default-constructible (kept simple for the device).
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  Result(Status error) : status_(error) {}       // NOLINT(google-explicit-constructor)

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  const T& value() const { return value_; }
  T& value() { return value_; }

 private:
  T value_{};
  Status status_{};
};

}  // namespace motorlab

// The payload of each message, described once (messages.cpp): its fields in wire order, each
// with its wire width, where it lives in the message struct, how many elements it has (one, a
// fixed array, or a count that earlier fields give) and the rule its own value must meet. The
// encoder, the decoder and the per-field part of check() all walk the same description, so
// they cannot disagree; rules that relate two fields (uMin < uMax) stay code beside it.
//
// A field is named with MOTORLAB_FIELD(Message, member, Field::kName, rule[, count]): the wire
// width and the array capacity come from the member's declared type and the position from
// offsetof, so the description cannot disagree with the struct either. Elements are copied
// with memcpy into and out of the member's own type (the structs are trivially copyable and
// standard layout; static_asserts in messages.cpp), so this is portable C++20 for the
// Cortex-M4F: no heap, no exceptions, no RTTI, float only.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include "core/protocol/messages.hpp"

namespace motorlab::protocol::layout {

enum class Wire : std::uint8_t { kU8, kU16, kU32, kU64, kF32 };
inline constexpr std::size_t widthOf(Wire w) {
  return w == Wire::kU8 ? 1 : w == Wire::kU16 ? 2 : w == Wire::kU64 ? 8 : 4;
}

// How many elements of a field are on the wire.
enum class CountKind : std::uint8_t {
  kOne,      // a scalar
  kAll,      // every element of a std::array member
  kField,    // the value of the u8 member at a
  kProduct,  // u8 at a times u8 at b (SET_MODEL's nx·nx)
  kSum,      // u8 at a plus u8 at b (CONTROLLER_INFO's nx + ny)
  kRest,     // the rest of the payload; the decoder stores the count in the u8 member at a
};
struct Count {
  CountKind kind = CountKind::kOne;
  std::uint8_t a = 0;  // offsets of u8 members of the message
  std::uint8_t b = 0;
};

// The rule a field's own value meets; refusals name the field, the rule in words and the range.
// The float rules come first (kFinite .. kPercent): checkElement tells them apart by that.
enum class RuleKind : std::uint8_t {
  kNone,
  kFinite,       // f32 finite, else kNotFinite
  kNonNegative,  // f32 finite, >= 0
  kPositive,     // f32 finite, > 0
  kNegative,     // f32 finite, < 0
  kDuty,         // f32 finite, in [-kMaxDuty, kMaxDuty]
  kPercent,      // f32 finite, in [0, kMaxDuty]
  kNonZero,      // integer >= 1
  kRange,        // integer in [min, max], else kOutOfRange
  kCapacity,  // integer in [1, max or the device's limit]: 0 is kOutOfRange, above kExceedsCapacity
  kFlags,     // integer with no bit outside the mask `max`
};
// A capacity rule's maximum taken from the device's limits rather than from the rule.
enum class Limit : std::uint8_t { kNone, kMaxNx, kMaxNy, kMaxNp, kMaxNc, kMaxIterations };
struct Rule {
  const char* text = "";  // the rule in words, for FieldError ("R > 0"); "" in the device build
  RuleKind kind = RuleKind::kNone;
  Limit limit = Limit::kNone;
  std::uint8_t min = 0;
  std::uint8_t max = 0;
};

struct FieldSpec {
  Rule rule;
  Wire wire = Wire::kU8;
  std::uint8_t capacity = 1;  // elements the member holds
  std::uint8_t offset = 0;    // offsetof the member in its message
  Field field = Field::kNone;
  Count count;
};
using Fields = std::span<const FieldSpec>;

// The payload's length with every array at its capacity: the fixed length of a message without
// variable parts, the largest otherwise.
constexpr std::size_t sizeAtCapacity(Fields fields) {
  std::size_t n = 0;
  for (const FieldSpec& f : fields) n += std::size_t{f.capacity} * widthOf(f.wire);
  return n;
}

// A rule's words. The device sends a refusal as its code and field alone, so its build keeps
// none of them (flash); the host's messages quote them.
constexpr const char* ruleText(const char* text) {
#ifdef MOTORLAB_DEVICE_BUILD
  (void)text;
  return "";
#else
  return text;
#endif
}

// ---- The interpreter (layout.cpp) -----------------------------------------------------------

// Serialises the fields of *message as laid out, without checks (counts above a member's
// capacity are cut to it).
void write(Writer& w, Fields fields, const void* message);
// Parses a payload into *message, checking each field's rule with the wire format's own limits
// as it is read, so that a refused size never indexes an array: kBadLength when the payload
// ends early or has bytes left, else the first field whose rule fails.
[[nodiscard]] FieldError read(const std::uint8_t* payload, std::size_t size, Fields fields,
                              void* message);
// The first field of *message whose rule fails for these limits.
[[nodiscard]] FieldError check(Fields fields, const void* message, const DeviceLimits& limits);

// ---- Building a description (constant expressions only) -----------------------------------

namespace detail {
// Not constexpr: reaching it while a description is built fails the build.
inline void descriptionDoesNotFitAByte() {}
constexpr std::uint8_t byteOf(std::size_t v) {
  if (v > 255) descriptionDoesNotFitAByte();
  return static_cast<std::uint8_t>(v);
}

template <typename T>
struct Member {
  using Element = T;
  static constexpr std::size_t kCapacity = 1;
  static constexpr CountKind kCount = CountKind::kOne;
};
template <typename E, std::size_t N>
struct Member<std::array<E, N>> {
  using Element = E;
  static constexpr std::size_t kCapacity = N;
  static constexpr CountKind kCount = CountKind::kAll;
};

template <typename E>
constexpr Wire wireOf() {
  if constexpr (std::is_enum_v<E>) {
    return wireOf<std::underlying_type_t<E>>();
  } else if constexpr (std::is_same_v<E, float>) {
    return Wire::kF32;
  } else {
    static_assert(std::is_integral_v<E>, "a wire field is an integer, an enum or a float");
    static_assert(sizeof(E) == 1 || sizeof(E) == 2 || sizeof(E) == 4 || sizeof(E) == 8);
    return sizeof(E) == 1   ? Wire::kU8
           : sizeof(E) == 2 ? Wire::kU16
           : sizeof(E) == 4 ? Wire::kU32
                            : Wire::kU64;
  }
}

template <typename T>
constexpr FieldSpec field(std::size_t offset, Field name, Rule rule, Count count = {}) {
  using M = Member<T>;
  static_assert(sizeof(typename M::Element) == widthOf(wireOf<typename M::Element>()));
  FieldSpec f;
  f.wire = wireOf<typename M::Element>();
  f.capacity = byteOf(M::kCapacity);
  f.offset = byteOf(offset);
  f.field = name;
  f.rule = rule;
  f.count = count.kind == CountKind::kOne ? Count{M::kCount, 0, 0} : count;
  return f;
}

// The offset of a u8 member that gives a count.
template <typename T>
constexpr std::uint8_t countAt(std::size_t offset) {
  static_assert(std::is_same_v<T, std::uint8_t>, "a count is a u8 member");
  return byteOf(offset);
}
}  // namespace detail

// Counts of variable arrays: MOTORLAB_COUNT(M, nx) names the u8 member nx of M.
#define MOTORLAB_COUNT(M, member) \
  ::motorlab::protocol::layout::detail::countAt<decltype(M::member)>(offsetof(M, member))
constexpr Count countOf(std::uint8_t a) {
  return {CountKind::kField, a, 0};
}
constexpr Count productOf(std::uint8_t a, std::uint8_t b) {
  return {CountKind::kProduct, a, b};
}
constexpr Count sumOf(std::uint8_t a, std::uint8_t b) {
  return {CountKind::kSum, a, b};
}
constexpr Count restOfPayload(std::uint8_t lengthAt) {
  return {CountKind::kRest, lengthAt, 0};
}

// Rules.
constexpr Rule makeRule(RuleKind kind, const char* text, std::uint8_t min = 0, std::uint8_t max = 0,
                        Limit limit = Limit::kNone) {
  return {ruleText(text), kind, limit, min, max};
}
constexpr Rule none() {
  return {};
}
constexpr Rule finite(const char* text = "finite") {
  return makeRule(RuleKind::kFinite, text);
}
constexpr Rule nonNegative(const char* text = ">= 0") {
  return makeRule(RuleKind::kNonNegative, text);
}
constexpr Rule positive(const char* text = "> 0") {
  return makeRule(RuleKind::kPositive, text);
}
constexpr Rule negative(const char* text) {
  return makeRule(RuleKind::kNegative, text);
}
constexpr Rule duty(const char* text) {
  return makeRule(RuleKind::kDuty, text);
}
constexpr Rule percent(const char* text) {
  return makeRule(RuleKind::kPercent, text);
}
constexpr Rule nonZero(const char* text = ">= 1") {
  return makeRule(RuleKind::kNonZero, text);
}
constexpr Rule range(std::uint8_t min, std::uint8_t max, const char* text) {
  return makeRule(RuleKind::kRange, text, min, max);
}
// An enum's known values: [0, E::kCount), or [1, E::kCount) when 0 means "none".
template <typename E>
constexpr Rule known(const char* text, std::uint8_t min = 0) {
  return range(min, detail::byteOf(static_cast<std::size_t>(E::kCount) - 1), text);
}
constexpr Rule capacity(std::uint8_t max, const char* text) {
  return makeRule(RuleKind::kCapacity, text, 1, max);
}
constexpr Rule capacity(Limit limit, const char* text) {
  return makeRule(RuleKind::kCapacity, text, 1, 0, limit);
}
constexpr Rule flagsIn(std::uint8_t mask, const char* text) {
  return makeRule(RuleKind::kFlags, text, 0, mask);
}

}  // namespace motorlab::protocol::layout

// One field of message M: MOTORLAB_FIELD(SetMode, duty, Field::kDuty, duty("...")), and for a
// variable array a count: MOTORLAB_FIELD(SetModel, a, Field::kA, finite(), productOf(...)).
#define MOTORLAB_FIELD(M, member, name, ...)                                                  \
  ::motorlab::protocol::layout::detail::field<decltype(M::member)>(offsetof(M, member), name, \
                                                                   __VA_ARGS__)

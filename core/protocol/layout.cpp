#include "core/protocol/layout.hpp"

#include <cmath>
#include <cstring>

namespace motorlab::protocol::layout {

namespace {

std::size_t elementsOf(const FieldSpec& f, const unsigned char* message) {
  switch (f.count.kind) {
    case CountKind::kOne:
      return 1;
    case CountKind::kAll:
      return f.capacity;
    case CountKind::kField:
    case CountKind::kRest:
      return message[f.count.a];
    case CountKind::kProduct:
      return std::size_t{message[f.count.a]} * message[f.count.b];
    case CountKind::kSum:
      return std::size_t{message[f.count.a]} + message[f.count.b];
  }
  return 0;
}

FieldError refusal(Error code, const FieldSpec& f, float value, float min = 0.0f,
                   float max = 0.0f) {
  FieldError e;
  e.code = code;
  e.field = f.field;
  e.rule = f.rule.text;
  e.value = value;
  e.min = min;
  e.max = max;
  return e;
}

FieldError badLength() {
  FieldError e;
  e.code = Error::kBadLength;
  return e;
}

// More elements than the member holds: the description gave a count no rule bounds.
FieldError overCapacity(const FieldSpec& f, std::size_t n) {
  return refusal(Error::kExceedsCapacity, f, static_cast<float>(n), 0.0f,
                 static_cast<float>(f.capacity));
}

std::uint32_t limitOf(const Rule& r, const DeviceLimits& limits) {
  switch (r.limit) {
    case Limit::kMaxNx:
      return limits.maxNx;
    case Limit::kMaxNy:
      return limits.maxNy;
    case Limit::kMaxNp:
      return limits.maxNp;
    case Limit::kMaxNc:
      return limits.maxNc;
    case Limit::kMaxIterations:
      return limits.maxIterations;
    case Limit::kNone:
      break;
  }
  return r.max;
}

std::uint32_t integerAt(std::size_t width, const unsigned char* p) {
  switch (width) {
    case 1:
      return p[0];
    case 2: {
      std::uint16_t v;
      std::memcpy(&v, p, sizeof v);
      return v;
    }
    default: {
      std::uint32_t v;
      std::memcpy(&v, p, sizeof v);
      return v;
    }
  }
}

FieldError checkFloat(const FieldSpec& f, float x) {
  if (!std::isfinite(x)) return refusal(Error::kNotFinite, f, x);
  switch (f.rule.kind) {
    case RuleKind::kNonNegative:
      if (x < 0.0f) return refusal(Error::kOutOfRange, f, x);
      break;
    case RuleKind::kPositive:
      if (!(x > 0.0f)) return refusal(Error::kOutOfRange, f, x);
      break;
    case RuleKind::kNegative:
      if (!(x < 0.0f)) return refusal(Error::kOutOfRange, f, x);
      break;
    case RuleKind::kDuty:
      if (x < -kMaxDuty || x > kMaxDuty)
        return refusal(Error::kOutOfRange, f, x, -kMaxDuty, kMaxDuty);
      break;
    case RuleKind::kPercent:
      if (x < 0.0f || x > kMaxDuty) return refusal(Error::kOutOfRange, f, x, 0.0f, kMaxDuty);
      break;
    default:
      break;
  }
  return {};
}

FieldError checkInteger(const FieldSpec& f, std::uint32_t v, const DeviceLimits& limits) {
  const Rule& r = f.rule;
  const auto value = static_cast<float>(v);
  switch (r.kind) {
    case RuleKind::kNonZero:
      if (v == 0) return refusal(Error::kOutOfRange, f, value);
      break;
    case RuleKind::kRange:
      if (v < r.min || v > r.max) return refusal(Error::kOutOfRange, f, value, r.min, r.max);
      break;
    case RuleKind::kCapacity: {
      const std::uint32_t max = limitOf(r, limits);
      if (v == 0 || v > max) {
        return refusal(v == 0 ? Error::kOutOfRange : Error::kExceedsCapacity, f, value, 1.0f,
                       static_cast<float>(max));
      }
      break;
    }
    case RuleKind::kFlags:
      if ((v & ~std::uint32_t{r.max}) != 0) return refusal(Error::kOutOfRange, f, value);
      break;
    default:
      break;
  }
  return {};
}

FieldError checkElement(const FieldSpec& f, const unsigned char* p, const DeviceLimits& limits) {
  if (f.rule.kind == RuleKind::kNone) return {};
  if (f.rule.kind <= RuleKind::kPercent) {
    float x;
    std::memcpy(&x, p, sizeof x);
    return checkFloat(f, x);
  }
  return checkInteger(f, integerAt(widthOf(f.wire), p), limits);
}

void writeElement(Writer& w, std::size_t width, const unsigned char* p) {
  switch (width) {
    case 1:
      w.u8(p[0]);
      break;
    case 2: {
      std::uint16_t v;
      std::memcpy(&v, p, sizeof v);
      w.u16(v);
      break;
    }
    case 4: {
      std::uint32_t v;
      std::memcpy(&v, p, sizeof v);
      w.u32(v);
      break;
    }
    default: {
      std::uint64_t v;
      std::memcpy(&v, p, sizeof v);
      w.u64(v);
      break;
    }
  }
}

void readElement(Reader& r, std::size_t width, unsigned char* p) {
  switch (width) {
    case 1:
      p[0] = r.u8();
      break;
    case 2: {
      const std::uint16_t v = r.u16();
      std::memcpy(p, &v, sizeof v);
      break;
    }
    case 4: {
      const std::uint32_t v = r.u32();
      std::memcpy(p, &v, sizeof v);
      break;
    }
    default: {
      const std::uint64_t v = r.u64();
      std::memcpy(p, &v, sizeof v);
      break;
    }
  }
}

}  // namespace

void write(Writer& w, Fields fields, const void* message) {
  const auto* base = static_cast<const unsigned char*>(message);
  for (const FieldSpec& f : fields) {
    const std::size_t width = widthOf(f.wire);
    std::size_t n = elementsOf(f, base);
    if (n > f.capacity) n = f.capacity;
    const unsigned char* p = base + f.offset;
    for (std::size_t i = 0; i < n; ++i, p += width) writeElement(w, width, p);
  }
}

FieldError read(const std::uint8_t* payload, std::size_t size, Fields fields, void* message) {
  Reader r(payload, size);
  auto* base = static_cast<unsigned char*>(message);
  for (const FieldSpec& f : fields) {
    const std::size_t width = widthOf(f.wire);
    std::size_t n = 0;
    if (f.count.kind == CountKind::kRest) {
      n = r.remaining() / width;
      if (n * width != r.remaining() || n > f.capacity) return badLength();
      base[f.count.a] = static_cast<unsigned char>(n);
    } else {
      n = elementsOf(f, base);
      if (n > f.capacity) return overCapacity(f, n);
    }
    unsigned char* const first = base + f.offset;
    for (std::size_t i = 0; i < n; ++i) readElement(r, width, first + i * width);
    if (!r.ok()) return badLength();
    for (std::size_t i = 0; i < n; ++i) {
      if (FieldError e = checkElement(f, first + i * width, kWireLimits); !e.ok()) return e;
    }
  }
  if (r.remaining() != 0) return badLength();
  return {};
}

FieldError check(Fields fields, const void* message, const DeviceLimits& limits) {
  const auto* base = static_cast<const unsigned char*>(message);
  for (const FieldSpec& f : fields) {
    const std::size_t width = widthOf(f.wire);
    const std::size_t n = elementsOf(f, base);
    if (n > f.capacity) return overCapacity(f, n);
    const unsigned char* p = base + f.offset;
    for (std::size_t i = 0; i < n; ++i, p += width) {
      if (FieldError e = checkElement(f, p, limits); !e.ok()) return e;
    }
  }
  return {};
}

}  // namespace motorlab::protocol::layout

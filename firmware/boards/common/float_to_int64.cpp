// float -> int64 conversion for the Cortex-M4F. libgcc's __aeabi_f2lz goes through double
// arithmetic (__aeabi_dmul, __aeabi_dsub), which the M4F's single-precision FPU can only
// emulate and which the image check forbids; core/plant casts its float count increments to
// int64. This version works on the IEEE-754 binary32 bits with integer operations only and
// truncates toward zero like the C++ cast; values beyond the int64 range (undefined for the
// cast) saturate. The linker takes it instead of libgcc's member.
#include <cstdint>
#include <cstring>

extern "C" long long __aeabi_f2lz(float value) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  const bool negative = (bits >> 31) != 0;
  const int exponent = static_cast<int>((bits >> 23) & 0xFFu) - 127;
  if (exponent < 0) return 0;  // |value| < 1 (and zero, denormals)
  if (exponent >= 63) return negative ? INT64_MIN : INT64_MAX;
  const std::uint64_t mantissa = (bits & 0x7FFFFFu) | 0x800000u;
  const std::uint64_t magnitude =
      exponent >= 23 ? mantissa << (exponent - 23) : mantissa >> (23 - exponent);
  return negative ? -static_cast<long long>(magnitude) : static_cast<long long>(magnitude);
}

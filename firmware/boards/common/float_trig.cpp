// newlib's sinf and cosf replaced for the images (float_trig.hpp says why); the linker takes
// these instead of libm's members, and with them none of its argument reduction.
#include "firmware/boards/common/float_trig.hpp"

extern "C" float sinf(float x) { return motorlab::firmware::trig::sine(x); }
extern "C" float cosf(float x) { return motorlab::firmware::trig::cosine(x); }

#!/usr/bin/env python3
"""The constants of firmware/boards/common/float_trig.hpp, computed with numpy.

pi/2 in three binary32 parts: PIO2_1 and PIO2_2 keep 8 significant bits each, so q * part is
exact for |q| < 2^16 (|x| < ~1e5 rad); PIO2_3 is the rest, rounded. The polynomials are least
squares on 4001 Chebyshev nodes of [-pi/4, pi/4]: sin r = r + r^3 (s1 + s2 r^2 + s3 r^4) in
relative error, cos r = 1 - r^2/2 + r^4 (k1 + k2 r^2 + k3 r^4). Prints them and the worst error
of the float evaluation against numpy's sin and cos."""
import numpy as np


def leading_bits(v, bits):
    m, e = np.frexp(v)
    return float(np.ldexp(np.floor(m * 2**bits) / 2**bits, e))


def main():
    pio2 = np.pi / 2
    p1 = leading_bits(pio2, 8)
    p2 = leading_bits(pio2 - p1, 8)
    p3 = float(np.float32(pio2 - p1 - p2))
    r = np.cos(np.linspace(0.0, np.pi, 4001)) * np.pi / 4
    z = r * r
    s = np.linalg.lstsq(np.stack([z, z**2, z**3], 1), (np.sin(r) - r) / r, rcond=None)[0]
    k = np.linalg.lstsq(np.stack([z**2, z**3, z**4], 1), np.cos(r) - 1 + z / 2, rcond=None)[0]
    f = np.float32
    s, k = [f(v) for v in s], [f(v) for v in k]
    for name, v in (("kPio2Part1", p1), ("kPio2Part2", p2), ("kPio2Part3", p3), ("kSin1", s[0]),
                    ("kSin2", s[1]), ("kSin3", s[2]), ("kCos1", k[0]), ("kCos2", k[1]),
                    ("kCos3", k[2])):
        print("%s = %.9e" % (name, float(v)))
    xs = f(np.linspace(-np.pi / 4, np.pi / 4, 20001))
    zs = xs * xs
    sin_f = xs + (xs * zs) * (s[0] + zs * (s[1] + zs * s[2]))
    cos_f = (f(1) - zs * f(0.5)) + (zs * zs) * (k[0] + zs * (k[1] + zs * k[2]))
    print("worst error on [-pi/4, pi/4]: sin %.2e, cos %.2e" % (
        np.max(np.abs(sin_f.astype(float) - np.sin(xs.astype(float)))),
        np.max(np.abs(cos_f.astype(float) - np.cos(xs.astype(float))))))


if __name__ == "__main__":
    main()

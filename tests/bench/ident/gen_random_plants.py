#!/usr/bin/env python3
"""Random plants for identification, in the suite's format: plants nobody here chose.

    gen_random_plants.py OUT_DIR COUNT SEED
    build/host-release/tests/bench/ident/ident_suite OUT_DIR [--true-order]

Each plant: order 1-6 (a fifth of them with an integrator), one or two inputs and outputs,
real poles with time constants from 0.01 to 10 s and resonances from 0.05 to 16 Hz with damping
0.03 to 0.9, random B and C; sampled so that the fastest pole turns 0.01 to 0.6 rad per sample
(oversampled to barely sampled; Ts within 0.5-50 ms); a record of at least eight time
constants of the slowest decay (500 to 40 000 samples); output noise 0.5-10 %; PRBS or random
PWM inputs held near the fastest pole's time scale. Simulation, noise, the true plant's
validation fit and the manifest are gen_ident_suite.py's, so ident_suite judges every case by
issue 13's rule (validation fit >= the true plant's - 1 point, integrators kept).
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "core",
                                "ident"))
import gen_ident_suite as suite  # noqa: E402


def random_poles(rng, n, integrators):
    """Continuous poles: `integrators` at 0, the rest real or in complex pairs."""
    poles = []
    while len(poles) < n - integrators:
        if n - integrators - len(poles) >= 2 and rng.random() < 0.5:
            wn = 10 ** rng.uniform(-0.5, 2.0)
            zeta = 10 ** rng.uniform(-1.5, -0.05)
            re, im = -zeta * wn, wn * np.sqrt(1 - zeta * zeta)
            poles += [complex(re, im), complex(re, -im)]
        else:
            poles.append(complex(-10 ** rng.uniform(-1.0, 2.0), 0))
    return poles + [0j] * integrators


def real_block_diagonal(poles):
    """A real A with these eigenvalues: real poles on the diagonal, 2 x 2 blocks for pairs."""
    n = len(poles)
    a = np.zeros((n, n))
    i = 0
    for p in poles:
        if p.imag == 0:
            a[i, i] = p.real
            i += 1
    for p in poles:
        if p.imag > 0:
            a[i:i + 2, i:i + 2] = [[p.real, p.imag], [-p.imag, p.real]]
            i += 2
    return a


def random_plant(rng, index):
    n = int(rng.integers(1, 7))
    nu = 1 if rng.random() < 0.75 else 2
    ny = 1 if rng.random() < 0.7 else 2
    integrators = 1 if rng.random() < 0.2 else 0
    poles = random_poles(rng, n, integrators)
    a = real_block_diagonal(poles)
    b = rng.standard_normal((n, nu))
    c = rng.standard_normal((ny, n))
    fastest = max(abs(p) for p in poles) or 1.0
    slowest_decay = min([-p.real for p in poles if abs(p) > 0] or [1.0])
    ts = 10 ** rng.uniform(np.log10(0.01 / fastest), np.log10(0.6 / fastest))
    ts = float("%.3g" % min(max(ts, 0.0005), 0.05))
    need = int(8.0 / (slowest_decay * ts))
    samples = min(int(min(max(need, 500), 40000) * rng.uniform(1.0, 2.0)), 40000)
    hold = max(1, int(0.3 / (fastest * ts)))
    inputs = []
    for _ in range(nu):
        if rng.random() < 0.5:
            inputs.append(("prbs", 1.0, int(rng.integers(1, max(2, 3 * hold) + 1))))
        else:
            inputs.append(("pwm", 1.0, hold, max(hold + 1, int(hold * rng.uniform(3, 30)))))
    return dict(name="rand%02d_n%d_%dx%d" % (index, n, nu, ny), fast=0, abc=(a, b, c), ts=ts,
                n=samples, inputs=inputs, noise=float(10 ** rng.uniform(-2.3, -1.0)),
                integrators=integrators)


def main():
    if len(sys.argv) != 4 or sys.argv[1].startswith("-"):
        sys.exit("usage: gen_random_plants.py OUT_DIR COUNT SEED")
    out, count, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(seed)
    rows = ["name,fast,nx,nu,ny,ts,n,integrators,input,noise,true_fit"]
    for i in range(count):
        case = random_plant(rng, i)
        ue, ye, _ = suite.run(case, 5000 + 2 * i)
        uv, yv, (ad, bd, c) = suite.run(case, 5001 + 2 * i)
        suite.write_csv(os.path.join(out, case["name"] + "_est.csv"), case["ts"], ue, ye)
        suite.write_csv(os.path.join(out, case["name"] + "_val.csv"), case["ts"], uv, yv)
        fit = suite.ls_fit(ad, bd, c, uv, yv)
        rows.append("%s,0,%d,%d,%d,%r,%d,%d,%s,%r,%s" % (
            case["name"], ad.shape[0], bd.shape[1], c.shape[0], case["ts"], case["n"],
            case["integrators"], "+".join(s[0] for s in case["inputs"]), case["noise"],
            ";".join("%.6f" % f for f in fit)))
    with open(os.path.join(out, "manifest.csv"), "w") as f:
        f.write("\n".join(rows) + "\n")


if __name__ == "__main__":
    main()

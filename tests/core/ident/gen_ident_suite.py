#!/usr/bin/env python3
"""The identification benchmark suite: plants unlike the paper's motor, simulated here with
numpy/scipy (not with our code), each as an estimation run and a validation run from other
seeds, plus a manifest with what each case must reach.

    gen_ident_suite.py OUT_DIR

Writes OUT_DIR/<case>_est.csv, OUT_DIR/<case>_val.csv (the motorlab CSV format: '# Ts:',
'# roles:' and '# units:' header lines) and OUT_DIR/manifest.csv, one row per case:

    name, fast, nx, nu, ny, ts, n, integrators, input, noise, true_fit

- fast = 1: the case is in the test command's subset (tests/core/ident, seconds, also under
  ASan); every case is in the benchmark (tests/bench/ident/ident_suite).
- integrators: poles of the true plant at s = 0 (the model must keep as many).
- true_fit: the validation fit [%] of the TRUE plant per output (';'-separated), simulated on
  the validation input from its least-squares initial state exactly as our validation and
  MATLAB's compare do, against the noisy validation output. The requirement (issue 13): our
  model's validation fit >= true_fit - 1 on every output.

Inputs are the paper's random PWM (random levels held for random times) or a PRBS (a random
+-a level per bit, each bit held for a fixed number of samples). Output noise is white and
Gaussian, its standard deviation a fraction of each noise-free output's.
"""
import os
import sys

import numpy as np
from scipy.linalg import expm


def c2d(a, b, ts):
    n, m = b.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = a
    blk[:n, n:] = b
    e = expm(blk * ts)
    return e[:n, :n], e[:n, n:]


def simulate(ad, bd, c, u, x0=None):
    """y[k] = C x[k], x[k+1] = Ad x[k] + Bd u[k]; u is N x nu."""
    n = ad.shape[0]
    x = np.zeros(n) if x0 is None else x0.copy()
    y = np.empty((u.shape[0], c.shape[0]))
    for k in range(u.shape[0]):
        y[k] = c @ x
        x = ad @ x + bd @ u[k]
    return y


def ls_fit(ad, bd, c, u, y):
    """Fit [%] per output of the model simulated from its least-squares initial state."""
    n = ad.shape[0]
    N, ny = y.shape
    y0 = simulate(ad, bd, c, u)
    o = np.empty((N * ny, n))
    p = c.copy()
    for k in range(N):
        o[k * ny:(k + 1) * ny] = p
        p = p @ ad
    x0, *_ = np.linalg.lstsq(o, (y - y0).reshape(-1), rcond=None)
    yh = y0 + (o @ x0).reshape(N, ny)
    return [100.0 * (1.0 - np.linalg.norm(y[:, i] - yh[:, i]) /
                     np.linalg.norm(y[:, i] - y[:, i].mean())) for i in range(ny)]


def random_pwm(rng, n, amp, hold_min, hold_max):
    u = np.empty(n)
    k = 0
    while k < n:
        h = rng.integers(hold_min, hold_max + 1)
        u[k:k + h] = rng.uniform(-amp, amp)
        k += h
    return u


def prbs(rng, n, amp, hold):
    bits = rng.integers(0, 2, size=n // hold + 1) * 2 - 1
    return amp * np.repeat(bits, hold)[:n].astype(float)


def modal(poles, gains):
    """A parallel sum of first-order terms g / (s - p) (real poles) as a diagonal model."""
    a = np.diag(poles)
    b = np.array(gains, dtype=float).reshape(-1, 1)
    return a, b, np.ones((1, len(poles)))


def tf2ss(num, den):
    """Controllable canonical form of num(s)/den(s) (deg num < deg den), as scipy's tf2ss."""
    from scipy.signal import tf2ss as sp_tf2ss
    a, b, c, d = sp_tf2ss(num, den)
    assert np.allclose(d, 0)
    return a, b, c


def plants():
    """(name, fast, a, b, c, ts, n, input(s), noise, integrators, units, closed-loop gain)."""
    out = []
    # 1. First order at 20 Hz, the shortest run.
    out.append(dict(name="first_order_20hz", fast=1, abc=modal([-2.0], [4.0]), ts=0.05, n=500,
                    inputs=[("prbs", 1.0, 2)], noise=0.05, integrators=0))
    # 2. A lightly damped resonance: zeta 0.03 at 4 Hz, 200 Hz sampling.
    wn, z = 2 * np.pi * 4.0, 0.03
    out.append(dict(name="resonance_zeta003", fast=1,
                    abc=tf2ss([wn * wn], [1, 2 * z * wn, wn * wn]), ts=0.005, n=4000,
                    inputs=[("pwm", 1.0, 5, 40)], noise=0.01, integrators=0))
    # 3. A non-minimum-phase zero at s = +2, order 3, 50 Hz.
    out.append(dict(name="nonminphase_zero", fast=1,
                    abc=tf2ss(np.polymul([10.0], [-0.5, 1.0]),
                              np.polymul([1.0, 1.0], [1.0, 3.0, 10.0])),
                    ts=0.02, n=2000, inputs=[("prbs", 1.0, 3)], noise=0.02, integrators=0))
    # 4. Time constants over three decades (0.01 .. 10 s), order 5, 500 Hz, N = 60 000.
    taus = [0.01, 0.04, 0.3, 1.5, 10.0]
    out.append(dict(name="three_decades", fast=0,
                    abc=modal([-1.0 / t for t in taus], [1.0 / t * g for t, g in
                                                          zip(taus, [0.4, 0.5, 0.6, 0.8, 1.0])]),
                    ts=0.002, n=60000, inputs=[("pwm", 1.0, 2, 2500)], noise=0.01, integrators=0))
    # 5. A double integrator with position and speed measured, 100 Hz.
    out.append(dict(name="double_integrator_2out", fast=1,
                    abc=(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [0.5]]), np.eye(2)),
                    ts=0.01, n=2000, inputs=[("pwm", 1.0, 5, 40)], noise=0.01, integrators=2))
    # 6. Two masses and a spring, viscous friction on the motor side: one integrator (the load
    #    position), a 12 Hz resonance; outputs load position and motor speed; 500 Hz.
    j1, j2, k, cs, b1 = 0.01, 0.02, 40.0, 0.02, 0.05
    a = np.array([[0, 1, 0, 0],
                  [-k / j1, -(cs + b1) / j1, k / j1, cs / j1],
                  [0, 0, 0, 1],
                  [k / j2, cs / j2, -k / j2, -cs / j2]])
    out.append(dict(name="two_mass_spring", fast=0,
                    abc=(a, np.array([[0], [1 / j1], [0], [0]]),
                         np.array([[0, 0, 1.0, 0], [0, 1.0, 0, 0]])),
                    ts=0.002, n=10000, inputs=[("prbs", 0.2, 4)], noise=0.02, integrators=1))
    # 7-9. Two inputs, two outputs, order 3, 20 Hz, at 1, 5 and 20 % output noise.
    a = np.array([[-1.0, 0, 0], [0, -2.0, 5.0], [0, -5.0, -2.0]])
    b = np.array([[1.0, 0], [0.5, 1.0], [0, 0.8]])
    c = np.array([[1.0, 0.5, 0], [0, 1.0, 0.3]])
    for lvl, fast in [(0.01, 0), (0.05, 1), (0.20, 0)]:
        out.append(dict(name="mimo_noise_%02d" % round(lvl * 100), fast=fast, abc=(a, b, c),
                        ts=0.05, n=2000, inputs=[("pwm", 1.0, 2, 20), ("prbs", 1.0, 3)],
                        noise=lvl, integrators=0))
    # 10. Closed-loop data: a stable second-order plant under u = 2 (r - y_measured), the
    #     measurement noise fed back into the input; PRBS reference; 100 Hz.
    out.append(dict(name="closed_loop_p", fast=1,
                    abc=tf2ss([15.0], np.polymul([1.0, 0.5], [1.0, 5.0])), ts=0.01, n=3000,
                    inputs=[("prbs", 1.0, 20)], noise=0.05, integrators=0, kp=2.0))
    # 11. Oversampled: poles at z = 0.999 and 0.996 (1 kHz, time constants 1 and 0.25 s), the
    #     data that used to fail at 15 000 rows and overflow at 30 000.
    ov = tf2ss([4.0], np.polymul([1.0, 1.0], [1.0, 4.0]))
    out.append(dict(name="oversampled_15k", fast=1, abc=ov, ts=0.001, n=15000,
                    inputs=[("pwm", 1.0, 100, 1000)], noise=0.01, integrators=0))
    out.append(dict(name="oversampled_30k", fast=0, abc=ov, ts=0.001, n=30000,
                    inputs=[("pwm", 1.0, 100, 1000)], noise=0.01, integrators=0))
    # 12. A DC motor at 2 kHz, N = 10^5: armature (2 ms), mechanics, position integrator;
    #     outputs position and armature current.
    L, R, K, J, bm = 0.002, 1.0, 0.05, 1e-4, 1e-5
    a = np.array([[-R / L, -K / L, 0], [K / J, -bm / J, 0], [0, 1.0, 0]])
    out.append(dict(name="motor_2khz_1e5", fast=0,
                    abc=(a, np.array([[1 / L], [0], [0]]), np.array([[0, 0, 1.0], [1.0, 0, 0]])),
                    ts=0.0005, n=100000, inputs=[("pwm", 1.0, 4, 40)], noise=0.02,
                    integrators=1))
    # 13. Order 6: resonances at 1 Hz (zeta 0.1) and 3 Hz (zeta 0.2) and a 0.5 s lag, 100 Hz.
    den = np.polymul(np.polymul([1, 2 * 0.1 * 2 * np.pi, (2 * np.pi) ** 2],
                                [1, 2 * 0.2 * 6 * np.pi, (6 * np.pi) ** 2]),
                     np.polymul([1, 2.0], [1, 20.0]))
    num = np.polymul([den[-1] / 10.0], [1.0, 10.0])
    out.append(dict(name="order6_two_resonances", fast=0, abc=tf2ss(num, den), ts=0.01, n=8000,
                    inputs=[("prbs", 1.0, 3)], noise=0.02, integrators=0))
    # 14. Two inputs, one output, slow (a heater and a fan on a temperature), 20 Hz.
    out.append(dict(name="two_inputs_slow", fast=0,
                    abc=(np.array([[-0.2, 0.1], [0.0, -0.8]]), np.array([[0.5, 0.0], [0.0, -0.6]]),
                         np.array([[1.0, 1.0]])),
                    ts=0.05, n=6000, inputs=[("prbs", 1.0, 40), ("pwm", 1.0, 20, 200)],
                    noise=0.03, integrators=0))
    return out


def run(case, seed):
    a, b, c = (np.asarray(x, dtype=float) for x in case["abc"])
    rng = np.random.default_rng(seed)
    n = case["n"]
    cols = []
    for spec in case["inputs"]:
        if spec[0] == "pwm":
            cols.append(random_pwm(rng, n, spec[1], spec[2], spec[3]))
        else:
            cols.append(prbs(rng, n, spec[1], spec[2]))
    r = np.column_stack(cols)
    ad, bd = c2d(a, b, case["ts"])
    ny = c.shape[0]
    if "kp" in case:
        # Closed loop: the noise on y reaches u through the controller.
        clean = simulate(ad, bd, c, r)  # for the noise scale only
        sd = case["noise"] * clean.std(axis=0)
        x = np.zeros(a.shape[0])
        u = np.empty_like(r)
        y = np.empty((n, ny))
        e = rng.standard_normal((n, ny)) * sd
        for k in range(n):
            y[k] = c @ x + e[k]
            u[k] = case["kp"] * (r[k] - y[k, 0])
            x = ad @ x + bd @ u[k]
        return u, y, (ad, bd, c)
    clean = simulate(ad, bd, c, r)
    y = clean + rng.standard_normal(clean.shape) * (case["noise"] * clean.std(axis=0))
    return r, y, (ad, bd, c)


def write_csv(path, ts, u, y):
    nu, ny = u.shape[1], y.shape[1]
    t = np.arange(u.shape[0]) * ts
    with open(path, "w") as f:
        f.write("# motorlab identification suite (tests/core/ident/gen_ident_suite.py)\n")
        f.write("# Ts: %r\n" % ts)
        f.write("# roles: time" + ", input" * nu + ", output" * ny + "\n")
        f.write("# units: s" + ", 1" * (nu + ny) + "\n")
        f.write("time," + ",".join("u%d" % i for i in range(nu)) + "," +
                ",".join("y%d" % i for i in range(ny)) + "\n")
        data = np.column_stack([t, u, y])
        np.savetxt(f, data, delimiter=",", fmt="%.17g")


def main():
    if len(sys.argv) != 2 or sys.argv[1].startswith("-"):
        sys.exit("usage: gen_ident_suite.py OUT_DIR (writes every case's runs and manifest.csv)")
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    rows = ["name,fast,nx,nu,ny,ts,n,integrators,input,noise,true_fit"]
    for i, case in enumerate(plants()):
        ue, ye, _ = run(case, 1000 + 2 * i)
        uv, yv, (ad, bd, c) = run(case, 1001 + 2 * i)
        write_csv(os.path.join(out, case["name"] + "_est.csv"), case["ts"], ue, ye)
        write_csv(os.path.join(out, case["name"] + "_val.csv"), case["ts"], uv, yv)
        fit = ls_fit(ad, bd, c, uv, yv)
        kinds = "+".join(s[0] for s in case["inputs"]) + ("+closed_loop" if "kp" in case else "")
        rows.append("%s,%d,%d,%d,%d,%r,%d,%d,%s,%r,%s" % (
            case["name"], case["fast"], ad.shape[0], bd.shape[1], c.shape[0], case["ts"],
            case["n"], case["integrators"], kinds, case["noise"],
            ";".join("%.6f" % f for f in fit)))
    with open(os.path.join(out, "manifest.csv"), "w") as f:
        f.write("\n".join(rows) + "\n")


if __name__ == "__main__":
    main()

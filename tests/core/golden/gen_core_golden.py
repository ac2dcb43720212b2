#!/usr/bin/env python3
"""Golden values for the core tests, computed with numpy/scipy independently of our C++.

Writes a C++ header (argument 1). Reads the paper's model from resources/models/paper-eq1.json.
Every quantity is built here from its textbook definition:
  ZOH by scipy.linalg.expm of the augmented block; Wang's F, Phi, H and gains by direct
  construction; constrained QPs solved exactly by enumerating active sets (KKT conditions);
  the steady-state Kalman gain by scipy.linalg.solve_discrete_are; xoshiro128++ and splitmix32
  re-implemented from their published descriptions.
"""
import itertools
import json
import os
import sys

import numpy as np
import scipy.linalg as sla

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
TS = 0.02
NP, NC, R_WEIGHT = 30, 4, 0.1
Q_OUT = np.array([1.0, 0.0])


def paper_model():
    with open(os.path.join(ROOT, "resources", "models", "paper-eq1.json")) as f:
        ct = json.load(f)["continuous"]
    return np.array(ct["A"], float), np.array(ct["B"], float), np.array(ct["C"], float)


def zoh(a, b, ts):
    n, m = b.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = a * ts
    blk[:n, n:] = b * ts
    e = sla.expm(blk)
    return e[:n, :n], e[:n, n:]


def wang(ad, bd, cd, np_, nc, q, r):
    nx, nu = bd.shape
    ny = cd.shape[0]
    aa = np.block([[ad, np.zeros((nx, ny))], [cd @ ad, np.eye(ny)]])
    ba = np.vstack([bd, cd @ bd])
    ca = np.hstack([np.zeros((ny, nx)), np.eye(ny)])
    f = np.vstack([ca @ np.linalg.matrix_power(aa, i) for i in range(1, np_ + 1)])
    phi = np.zeros((np_ * ny, nc * nu))
    for i in range(np_):
        for j in range(nc):
            if i >= j:
                phi[i * ny:(i + 1) * ny, j * nu:(j + 1) * nu] = (
                    ca @ np.linalg.matrix_power(aa, i - j) @ ba)
    qbar = np.diag(np.tile(q, np_))
    h = phi.T @ qbar @ phi + r * np.eye(nc * nu)
    kfull = np.linalg.solve(h, phi.T @ qbar)
    rs_bar = np.tile(np.eye(ny), (np_, 1))
    ky = (kfull @ rs_bar)[:nu, :]
    kmpc = (kfull @ f)[:nu, :]
    return dict(aa=aa, ba=ba, F=f, Phi=phi, H=h, Kfull=kfull, Ky=ky, Kmpc=kmpc)


def loop_radius(ad, bd, cd, np_, nc, q, r):
    """Largest |z| of the unconstrained receding-horizon loop, built in the plant's own
    coordinates s = [x(k); x(k-1); u(k-1)] (no augmented model): u(k) = u(k-1) + du(k) with
    du(k) = -Kx (x(k) - x(k-1)) - Ky' C x(k). Its nx extra poles are at 0 (a state that breaks
    x(k) = A x(k-1) + B u(k-1) is gone after one step), so they leave the radius alone."""
    w = wang(ad, bd, cd, np_, nc, q, r)
    nx, nu = bd.shape
    kx, ky = w["Kmpc"][:, :nx], w["Kmpc"][:, nx:]
    gu = np.hstack([-kx - ky @ cd, kx, np.eye(nu)])
    top = np.hstack([ad, np.zeros((nx, nx + nu))]) + bd @ gu
    shift = np.hstack([np.eye(nx), np.zeros((nx, nx + nu))])
    return float(np.abs(np.linalg.eigvals(np.vstack([top, shift, gu]))).max())


def qp_exact(e, f, m, g, max_active=None):
    """min 1/2 x'Ex + f'x s.t. Mx <= g, by enumerating active sets (strictly convex QP)."""
    n = e.shape[0]
    rows = m.shape[0]
    max_active = n if max_active is None else max_active
    best = None
    for k in range(0, min(rows, max_active) + 1):
        for act in itertools.combinations(range(rows), k):
            act = list(act)
            ma = m[act, :]
            kkt = np.block([[e, ma.T], [ma, np.zeros((k, k))]])
            rhs = np.concatenate([-f, g[act]])
            try:
                sol = np.linalg.solve(kkt, rhs)
            except np.linalg.LinAlgError:
                continue
            x, lam = sol[:n], sol[n:]
            if np.all(lam >= -1e-10) and np.all(m @ x <= g + 1e-9):
                cost = 0.5 * x @ e @ x + f @ x
                if best is None or cost < best[0] - 1e-12:
                    best = (cost, x)
        if best is not None:
            return best[1]
    raise RuntimeError("no feasible active set")


def mpc_constraints(nc, u_prev, umin, umax, dumin=None, dumax=None):
    tri = np.tril(np.ones((nc, nc)))
    m = [tri, -tri]
    g = [np.full(nc, umax - u_prev), np.full(nc, -umin + u_prev)]
    if dumax is not None:
        m += [np.eye(nc), -np.eye(nc)]
        g += [np.full(nc, dumax), np.full(nc, -dumin)]
    return np.vstack(m), np.concatenate(g)


def splitmix32(state):
    state = (state + 0x9E3779B9) & 0xFFFFFFFF
    z = state
    z = ((z ^ (z >> 16)) * 0x85EBCA6B) & 0xFFFFFFFF
    z = ((z ^ (z >> 13)) * 0xC2B2AE35) & 0xFFFFFFFF
    return state, z ^ (z >> 16)


def xoshiro128pp(seed, count):
    st, s = seed, []
    for _ in range(4):
        st, w = splitmix32(st)
        s.append(w)
    rotl = lambda x, k: ((x << k) | (x >> (32 - k))) & 0xFFFFFFFF
    out = []
    for _ in range(count):
        out.append((rotl((s[0] + s[3]) & 0xFFFFFFFF, 7) + s[0]) & 0xFFFFFFFF)
        t = (s[1] << 9) & 0xFFFFFFFF
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 11)
    return out


class Header:
    def __init__(self):
        self.lines = ["// Generated by tests/core/golden/gen_core_golden.py. Do not edit.",
                      "#pragma once", "#include <cstdint>", "namespace golden {"]

    def arr(self, name, a, kind="double"):
        a = np.atleast_1d(np.asarray(a))
        flat = a.reshape(-1)  # row-major
        if kind == "double":
            body = ", ".join(repr(float(v)) for v in flat)
        else:
            body = ", ".join(str(int(v)) + ("u" if kind == "std::uint32_t" else "") for v in flat)
        self.lines.append(f"inline constexpr {kind} {name}[] = {{{body}}};")
        if a.ndim == 2:
            self.lines.append(f"inline constexpr int {name}Rows = {a.shape[0]}, {name}Cols = {a.shape[1]};")

    def scalar(self, name, v, kind="double"):
        self.lines.append(f"inline constexpr {kind} {name} = {v!r};")

    def write(self, path):
        self.lines.append("}  // namespace golden")
        with open(path, "w") as f:
            f.write("\n".join(self.lines) + "\n")


def main():
    out = Header()
    a, b, c = paper_model()
    out.arr("kPaperA", a)
    out.arr("kPaperB", b)
    out.arr("kPaperC", c)
    out.arr("kPaperPolesRe", np.sort_complex(np.linalg.eigvals(a)).real)
    out.arr("kPaperPolesIm", np.sort_complex(np.linalg.eigvals(a)).imag)
    ad, bd = zoh(a, b, TS)
    out.arr("kPaperAd", ad)
    out.arr("kPaperBd", bd)
    out.arr("kPaperDcGain", -c @ np.linalg.solve(a, b))

    w = wang(ad, bd, c, NP, NC, Q_OUT, R_WEIGHT)
    out.arr("kF", w["F"])
    out.arr("kPhi", w["Phi"])
    out.arr("kH", w["H"])
    out.arr("kKy", w["Ky"])
    out.arr("kKmpc", w["Kmpc"])

    # Constrained moves of the Table 1 MPC at rest towards a 2 m step (the model's position
    # gain is negative, so the optimum drives the duty down): previous input -97 % against the
    # -100 % bound, and previous input 0 with |du| <= 2 % per sample.
    xa = np.zeros(6)
    rs = np.tile([2.0, 0.0], NP)
    e = 2 * w["H"]
    fvec = -2 * w["Phi"].T @ np.diag(np.tile(Q_OUT, NP)) @ (rs - w["F"] @ xa)
    du_free = np.linalg.solve(w["H"], w["Phi"].T @ np.diag(np.tile(Q_OUT, NP)) @ (rs - w["F"] @ xa))
    out.arr("kStepFreeDu", du_free)
    m1, g1 = mpc_constraints(NC, -97.0, -100.0, 100.0)
    out.arr("kStepDuUBounded", qp_exact(e, fvec, m1, g1))
    m2, g2 = mpc_constraints(NC, 0.0, -100.0, 100.0, -2.0, 2.0)
    out.arr("kStepDuDuBounded", qp_exact(e, fvec, m2, g2))
    # A state in mid-manoeuvre, previous input 90 %: the upper duty bound binds later in the horizon.
    xa2 = np.array([0.01, -0.02, 0.005, 0.03, 0.4, 1.2])
    fvec2 = -2 * w["Phi"].T @ np.diag(np.tile(Q_OUT, NP)) @ (rs - w["F"] @ xa2)
    m3, g3 = mpc_constraints(NC, 90.0, -100.0, 100.0, -15.0, 15.0)
    out.arr("kMidXa", xa2)
    out.arr("kMidDu", qp_exact(e, fvec2, m3, g3))

    # Degenerate MPC QPs: duty and rate bounds that meet. With u(k-1) = umax - j*dumax the
    # optimum that pushes up takes j full-rate moves and then sits on the duty bound, so the
    # duty row at move j-1 and the j rate rows before it are all active and linearly dependent.
    # Such active sets defeat a plain exact polish; the solver has to skip the dependent rows.
    deg = {"g": [], "x": [], "rank_deficient": 0}
    m_deg = None
    for j in (1, 2, 3, 4):
        for sign in (1.0, -1.0):
            for scale in (5.0, 20.0, 80.0):
                u_prev = sign * (20.0 - 2.0 * j)
                # Push hard towards the bound: the reference that drives the duty in its direction
                # (the position gain is negative).
                rs_d = np.tile([-2.0 * sign * scale, 0.0], NP)
                fd = -2 * w["Phi"].T @ np.diag(np.tile(Q_OUT, NP)) @ (rs_d - w["F"] @ xa)
                md, gd = mpc_constraints(NC, u_prev, -20.0, 20.0, -2.0, 2.0)
                m_deg = md
                xd = qp_exact(e, fd, md, gd, max_active=md.shape[0])
                active = np.abs(md @ xd - gd) < 1e-8
                if np.linalg.matrix_rank(md[active]) < active.sum():
                    deg["rank_deficient"] += 1
                deg["g"] += list(gd)
                deg["x"] += list(xd)
                deg.setdefault("f", []).extend(list(fd))
    out.scalar("kDegCount", len(deg["g"]) // m_deg.shape[0], "int")
    out.scalar("kDegRows", m_deg.shape[0], "int")
    out.scalar("kDegRankDeficient", deg["rank_deficient"], "int")
    out.arr("kDegE", e.reshape(-1))
    out.arr("kDegM", m_deg.reshape(-1))
    out.arr("kDegf", deg["f"])
    out.arr("kDegg", deg["g"])
    out.arr("kDegx", deg["x"])

    # Random strictly convex, feasible QPs for Hildreth.
    rng = np.random.default_rng(20261213)
    count = 60
    sizes, mats = [], {"E": [], "f": [], "M": [], "g": [], "x": []}
    for _ in range(count):
        n = int(rng.integers(2, 7))
        m = int(rng.integers(2, 11))
        l = rng.normal(size=(n, n))
        e_ = l @ l.T + 0.5 * np.eye(n)
        f_ = rng.normal(size=n) * 5
        m_ = rng.normal(size=(m, n))
        xf = rng.normal(size=n) * 0.3
        g_ = m_ @ xf + rng.uniform(0.0, 1.0, size=m)
        x_ = qp_exact(e_, f_, m_, g_)
        sizes += [n, m]
        mats["E"] += list(e_.reshape(-1))
        mats["f"] += list(f_)
        mats["M"] += list(m_.reshape(-1))
        mats["g"] += list(g_)
        mats["x"] += list(x_)
    out.scalar("kQpCount", count, "int")
    out.arr("kQpSizes", sizes, "int")
    for k, v in mats.items():
        out.arr("kQp" + k, v)

    # Steady-state Kalman gain, position measured, Qn = B B' + 1e-8 I, Rn = (2 pi 0.13/2000)^2/12.
    cm = c[:1, :]
    qn = bd @ bd.T * 1.0 + 1e-8 * np.eye(4)
    rn = np.array([[(2 * np.pi * 0.13 / 2000) ** 2 / 12]])
    p = sla.solve_discrete_are(ad.T, cm.T, qn, rn)
    out.arr("kKalmanGain", p @ cm.T @ np.linalg.inv(cm @ p @ cm.T + rn))

    # The unconstrained loop's spectral radius: the paper's model under Table 1, with both
    # outputs weighted, and a slow motor (tau 1 s, 0.02 m/s per % duty) on which Np 30 is too short;
    # the shortest Np of SET_MPC's 1..60 that holds it.
    out.scalar("kLoopPaperRadius", loop_radius(ad, bd, c, NP, NC, Q_OUT, R_WEIGHT))
    out.scalar("kLoopPaperBothRadius", loop_radius(ad, bd, c, NP, NC, np.array([1.0, 0.5]), R_WEIGHT))
    tau, gain = 1.0, 0.02
    slow_ad, slow_bd = zoh(np.array([[0.0, 1.0], [0.0, -1.0 / tau]]), np.array([[0.0], [gain / tau]]), TS)
    out.arr("kSlowAd", slow_ad)
    out.arr("kSlowBd", slow_bd)
    out.scalar("kSlowRadiusNp30", loop_radius(slow_ad, slow_bd, np.eye(2), NP, NC, Q_OUT, R_WEIGHT))
    out.scalar("kSlowStableFromNp", next(n for n in range(NC, 61)
                                         if loop_radius(slow_ad, slow_bd, np.eye(2), n, NC, Q_OUT, R_WEIGHT) < 1.0), "int")
    # The device takes Np <= 50, where none holds it: the largest R of 0.1 * 10^(-k/2),
    # k = 1..8, that holds it at Np 30 (R goes to the device in single precision).
    slow_r = next(float(np.float32(R_WEIGHT * 10 ** (-k / 2))) for k in range(1, 9)
                  if loop_radius(slow_ad, slow_bd, np.eye(2), NP, NC, Q_OUT,
                                 float(np.float32(R_WEIGHT * 10 ** (-k / 2)))) < 1.0)
    out.scalar("kSlowStableR", slow_r)
    out.scalar("kSlowStableRRadius", loop_radius(slow_ad, slow_bd, np.eye(2), NP, NC, Q_OUT, slow_r))
    # A motor with tau 0.57 s (3.5 cm/s per %): Np 30 too short, a longer one within 50 holds it.
    tau = 0.57
    mid_ad, mid_bd = zoh(np.array([[0.0, 1.0], [0.0, -1.0 / tau]]), np.array([[0.0], [gain / tau]]), TS)
    out.scalar("kMidRadiusNp30", loop_radius(mid_ad, mid_bd, np.eye(2), NP, NC, Q_OUT, R_WEIGHT))
    out.scalar("kMidStableFromNp", next(n for n in range(NC, 51)
                                        if loop_radius(mid_ad, mid_bd, np.eye(2), n, NC, Q_OUT, R_WEIGHT) < 1.0), "int")
    # Random discrete models (orders 1-4, one or two outputs, some with an unweighted output),
    # horizons and weights: the radius in the plant's coordinates against the C++ augmented form.
    rng_loop = np.random.default_rng(20261225)
    loop = {"dims": [], "A": [], "B": [], "C": [], "q": [], "radius": []}
    for _ in range(40):
        nx_, ny_ = int(rng_loop.integers(1, 5)), int(rng_loop.integers(1, 3))
        a_ = rng_loop.normal(size=(nx_, nx_))
        a_ *= rng_loop.uniform(0.3, 1.05) / max(1e-9, np.abs(np.linalg.eigvals(a_)).max())
        b_, c_ = rng_loop.normal(size=(nx_, 1)), rng_loop.normal(size=(ny_, nx_))
        q_ = np.append(rng_loop.uniform(0.1, 1.0, size=1), rng_loop.choice([0.0, 0.7], size=ny_ - 1))
        np_ = int(rng_loop.integers(5, 41))
        nc_ = int(rng_loop.integers(1, min(np_, 6) + 1))
        r_ = float(rng_loop.choice([0.01, 0.1, 1.0]))
        loop["dims"] += [nx_, ny_, np_, nc_]
        loop["A"] += list(a_.reshape(-1))
        loop["B"] += list(b_.reshape(-1))
        loop["C"] += list(c_.reshape(-1))
        loop["q"] += list(q_) + [r_]
        loop["radius"].append(loop_radius(a_, b_, c_, np_, nc_, q_, r_))
    out.arr("kLoopDims", loop["dims"], "int")
    for k in ("A", "B", "C", "q", "radius"):
        out.arr("kLoop" + k, loop[k])

    out.arr("kXoshiroSeed1", xoshiro128pp(1, 8), "std::uint32_t")
    out.arr("kXoshiroSeed12345", xoshiro128pp(12345, 8), "std::uint32_t")
    out.write(sys.argv[1])


if __name__ == "__main__":
    main()

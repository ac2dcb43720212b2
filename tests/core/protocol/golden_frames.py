#!/usr/bin/env python3
"""Golden wire frames for test_core_protocol, written from the spec in DESIGN.md, not from our
code: fields packed little-endian one by one, framed by wire_spec.py (CRC-16/CCITT-FALSE, COBS).

Usage: golden_frames.py OUT.hpp
"""
import struct
import sys

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
from wire_spec import f32, frame  # noqa: E402

frames = {}
# HELLO seq 0: protocol version 7.
frames["Hello"] = (0x01, 0, struct.pack("<H", 7))
# HEARTBEAT seq 1: no payload.
frames["Heartbeat"] = (0x02, 1, b"")
# SET_MODE seq 7: closed loop (3), duty 12.5 %.
frames["SetMode"] = (0x04, 7, bytes([3]) + f32(12.5))
# SET_MODEL seq 8: nx 2, nu 1, ny 2, Ts 0.02, A, B, C row-major.
frames["SetModel"] = (0x05, 8, bytes([2, 1, 2]) + f32(0.02) + f32(1.0, 0.02, 0.0, 0.9) +
                      f32(0.001, 0.05) + f32(1.0, 0.0, 0.0, 1.0))
# SET_ESTIMATOR seq 9: friction (2), Q 1e-4, R 1e-6 and 1e-2, dead band 2 %, Coulomb levels
# +2.5 % and -2.25 %; no motor constants (R 0, L 0, Ke 0), current noise 0.02 A, no flags.
frames["SetEstimator"] = (0x07, 9, bytes([2]) + f32(1e-4, 1e-6, 1e-2, 2.0, 2.5, -2.25) +
                          f32(0.0, 0.0, 0.0, 0.02) + bytes([0]))
# SET_ESTIMATOR seq 21: current (3), the default Kalman terms, dead band 2 %, hold band +2.48 %
# and -2.5 %, R 0.6 ohm, L 1.5 mH, Ke 3.877 V s/m, current noise 0.02 A, flags 1 (friction
# feed-forward).
frames["SetEstimatorCurrent"] = (0x07, 21, bytes([3]) + f32(1e-4, 1e-6, 1e-2, 2.0, 2.48, -2.5) +
                                 f32(0.6, 1.5e-3, 3.877, 0.02) + bytes([1]))
# SETPOINT_CHUNK seq 200: start 1000, 3 samples 0, 0.5, -2.
frames["SetpointChunk"] = (0x0A, 200, struct.pack("<IB", 1000, 3) + f32(0.0, 0.5, -2.0))
# NACK seq 9: refused seq 42 of type SET_MODEL, code exceeds capacity (5), detail 4.
frames["Nack"] = (0x83, 9, bytes([42, 0x05, 5, 4]))
# TELEMETRY seq 255: closed loop (3), ..., flags 0x0282 (model loaded, latched, constraint
# active: bits 9, 7, 1), latch cause 5 (overrun), current -3.25 A, supply 23.5 V.
frames["Telemetry"] = (0x84, 255,
                       struct.pack("<QIB", 123456789012, 4242, 3) + f32(-37.5) +
                       struct.pack("<i", -2000) + f32(-0.8168, 1.25, -0.8, 1.2, -1.0) +
                       struct.pack("<HHHB", 7, 35, 0x0282, 5) + f32(-3.25, 23.5))
# CLEAR_FAULT seq 3: no payload.
frames["ClearFault"] = (0x0D, 3, b"")
# SET_LIMITS seq 4: position window 1.5 m, divergence bound 0.25 m.
frames["SetLimits"] = (0x0E, 4, f32(1.5, 0.25))
# HELLO_ACK seq 0: protocol 5, firmware 0.2.0, git "abcd1234", board 1 (Discovery), nx 6,
# ny 2, Np 50, Nc 6, setpoint buffer 256, 20000 us, 50 Hz, max iterations 60, latch 2 (e-stop),
# rig: wheel radius 0.13 m, 2000 counts/rev, current sensor 0.09 V/A zero at 1.65 V, supply
# divider 0.125.
frames["HelloAck"] = (0x81, 0, struct.pack("<HBBB", 5, 0, 2, 0) + b"abcd1234" +
                      struct.pack("<BBBBBHIHHB", 1, 6, 2, 50, 6, 256, 20000, 50, 60, 2) +
                      f32(0.13) + struct.pack("<I", 2000) + f32(0.09, 1.65, 0.125))
# SET_RIG seq 24: wheel radius 0.05 m, 4096 counts/rev, current sensor 0.066 V/A zero at 2.5 V,
# supply divider 1/11.
frames["SetRig"] = (0x0F, 24, f32(0.05) + struct.pack("<I", 4096) + f32(0.066, 2.5, 1.0 / 11.0))
# NACK seq 11: refused seq 7 of type SET_MODE, code latched (13), detail 1 (link lost).
frames["NackLatched"] = (0x83, 11, bytes([7, 0x04, 13, 1]))
# LINK_COUNTERS seq 12: frames, CRC, framing, dropped bytes, duplicates, lost, tx dropped.
frames["LinkCounters"] = (0x88, 12, struct.pack("<7I", 100000, 3, 2, 17, 1, 4, 0))
# CONTROLLER_INFO seq 10: nx 2, ny 2, Np 30, Nc 4, 16 constraint rows, Ky (2), Kmpc (nx + ny).
frames["ControllerInfo"] = (0x87, 10, bytes([2, 2, 30, 4]) + struct.pack("<H", 16) +
                            f32(0.75, 0.0) + f32(12.5, -3.25, 0.75, 0.0))
# STOP seq 2: no payload.
frames["Stop"] = (0x03, 2, b"")
# SET_MODEL seq 13: nx 3, nu 1, ny 1 (nx != ny, so the array sizes nx*nx, nx*nu, ny*nx differ).
frames["SetModelNx3Ny1"] = (0x05, 13, bytes([3, 1, 1]) + f32(0.02) +
                            f32(1.0, 0.02, 0.0, 0.0, 0.95, 0.01, 0.0, -0.1, 0.8) +
                            f32(0.0, 0.001, 0.05) + f32(1.0, 0.0, 0.5))
# SET_MPC seq 14: Np 30, Nc 4, weights 1 and 0.05, R 0.1, u in [-80, 90] %, du in [-20, 25] %,
# flags 3 (output bounds, preview), yMin (-3, -6), yMax (3, 6), 60 iterations, tolerance 1e-5.
frames["SetMpc"] = (0x06, 14, bytes([30, 4]) + f32(1.0, 0.05, 0.1, -80.0, 90.0, -20.0, 25.0) +
                    bytes([3]) + f32(-3.0, -6.0, 3.0, 6.0) + struct.pack("<H", 60) + f32(1e-5))
# SET_ESTIMATOR seq 15: Kalman (1), Q 1e-3, R position 2e-6, R speed 0.05, no friction terms,
# no motor constants, current noise 0.02 A, no flags.
frames["SetEstimatorKalman"] = (0x07, 15, bytes([1]) + f32(1e-3, 2e-6, 0.05, 0.0, 0.0, 0.0) +
                                f32(0.0, 0.0, 0.0, 0.02) + bytes([0]))
# START_EXCITATION seq 16: chirp (2), seed 0xDEADBEEF, 60 s, amplitude 60 %, min 20 %,
# offset -10 %, hold 2..25, PRBS order 11, f0 0.1 Hz, f1 10 Hz, period 5 s, 4 steps, limit 1.5 m.
frames["StartExcitation"] = (0x08, 16, bytes([2]) + struct.pack("<I", 0xDEADBEEF) +
                             f32(60.0, 60.0, 20.0, -10.0) + struct.pack("<HHB", 2, 25, 11) +
                             f32(0.1, 10.0, 5.0) + bytes([4]) + f32(1.5))
# START_EXCITATION seq 24: alternating steps (5, protocol 6), seed 1, 40 s, amplitude 25 %, min
# 15 %, offset 0, hold 50..50, PRBS order 9, f0 0.1 Hz, f1 5 Hz, period 10 s, 10 steps, no limit.
frames["StartExcitationAlternating"] = (0x08, 24, bytes([5]) + struct.pack("<I", 1) +
                                        f32(40.0, 25.0, 15.0, 0.0) +
                                        struct.pack("<HHB", 50, 50, 9) + f32(0.1, 5.0, 10.0) +
                                        bytes([10]) + f32(0.0))
# SET_REFERENCE seq 17: trapezoid (4), amplitude 2, offset -0.5, start 1, period 8, slope 0.75,
# ramp 2.5, hold 1.5, 1200 samples.
frames["SetReference"] = (0x09, 17, bytes([4]) + f32(2.0, -0.5, 1.0, 8.0, 0.75, 2.5, 1.5) +
                          struct.pack("<I", 1200))
# SET_TELEMETRY seq 18: 50 Hz, decimation 4.
frames["SetTelemetry"] = (0x0B, 18, struct.pack("<HH", 50, 4))
# GET_INFO seq 19: no payload.
frames["GetInfo"] = (0x0C, 19, b"")
# ACK seq 20: acknowledged seq 200 of type SET_MODEL.
frames["Ack"] = (0x82, 20, bytes([200, 0x05]))
# FAULT seq 21: link lost (1) in closed loop (3) at 987654321 us, 300 ms silent.
frames["Fault"] = (0x85, 21, bytes([1, 3]) + struct.pack("<Q", 987654321) + f32(300.0))
# LOG seq 22: warning (2), "model rejected: nx > 6".
frames["Log"] = (0x86, 22, bytes([2]) + b"model rejected: nx > 6")
# CONTROLLER_INFO seq 23: nx 3, ny 1, Np 30, Nc 4, 8 constraint rows, Ky (1), Kmpc (nx + ny).
frames["ControllerInfoNx3Ny1"] = (0x87, 23, bytes([3, 1, 30, 4]) + struct.pack("<H", 8) +
                                  f32(0.5) + f32(10.0, -2.0, 0.25, 0.5))
# A raw frame with a 252-byte payload and no zero: the 0xFF COBS code, then a longer tail.
frames["Long"] = (0x7E, 0x11, bytes((i % 255) + 1 for i in range(252)))


def c_array(name: str, data: bytes) -> str:
    body = ", ".join(f"0x{b:02X}" for b in data)
    return f"inline constexpr std::uint8_t {name}[] = {{{body}}};\n"


out = ["// Generated by golden_frames.py from the spec; do not edit.\n", "#pragma once\n",
       "#include <cstdint>\n\n", "namespace golden {\n"]
for name, (t, s, p) in frames.items():
    out.append(f"inline constexpr std::uint8_t k{name}Type = 0x{t:02X};\n")
    out.append(f"inline constexpr std::uint8_t k{name}Seq = {s};\n")
    out.append(c_array(f"k{name}Payload", p if p else b"\x00"))
    out.append(f"inline constexpr unsigned k{name}PayloadSize = {len(p)};\n")
    out.append(c_array(f"k{name}Wire", frame(t, s, p)))
out.append("}  // namespace golden\n")
with open(sys.argv[1], "w", encoding="ascii") as fh:
    fh.write("".join(out))

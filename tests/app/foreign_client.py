#!/usr/bin/env python3
"""A client of the wire protocol written by a stranger from the spec alone
(core/protocol/README.md, DESIGN.md's wire-protocol section, docs/safety.md; the framing from
tests/core/protocol/wire_spec.py), against motorlab-sim on its pseudo-terminal. Each check is a
requirement of the spec, asserted with a message that names it.

Usage: foreign_client.py MOTORLAB_SIM_EXE
"""
import os
import random
import select
import struct
import subprocess
import sys
import termios
import threading
import time
import tty

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "core", "protocol"))
from wire_spec import cobs_encode, crc16_ccitt_false, f32, frame  # noqa: E402

HELLO, HEARTBEAT, STOP, SET_MODE, SET_MODEL, SET_MPC, SET_ESTIMATOR = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07
START_EXCITATION, SET_REFERENCE, SETPOINT_CHUNK, SET_TELEMETRY, GET_INFO = 0x08, 0x09, 0x0A, 0x0B, 0x0C
CLEAR_FAULT, SET_LIMITS, SET_RIG = 0x0D, 0x0E, 0x0F
HELLO_ACK, ACK, NACK, TELEMETRY, FAULT, LOG, CONTROLLER_INFO, LINK_COUNTERS = range(0x81, 0x89)
IDLE, OPEN_LOOP, EXCITATION, CLOSED_LOOP = 0, 1, 2, 3
LINK_LOST, ESTOP, POSITION_WINDOW = 1, 2, 3  # FaultCode (docs/safety.md)
LATCHED_BIT = 1 << 7  # TELEMETRY status flags
MODEL_AND_MPC_LOADED = (1 << 9) | (1 << 10)
# NACK codes
ERR_UNKNOWN_TYPE, ERR_BAD_LENGTH, ERR_OUT_OF_RANGE, ERR_NOT_FINITE, ERR_EXCEEDS = 1, 2, 3, 4, 5
ERR_WRONG_MODE, ERROR_LATCHED, ERR_FAULT_ACTIVE = 12, 13, 14
NAN, INF = float("nan"), float("inf")
PROTOCOL_VERSION = 7
PERIOD_S = 0.02


def cobs_decode(data):
    """Canonical COBS back to bytes, or None if malformed."""
    out = bytearray()
    i = 0
    while i < len(data):
        code = data[i]
        if code == 0 or i + code > len(data):
            return None
        out += data[i + 1:i + code]
        i += code
        if code != 0xFF and i < len(data):
            out.append(0)
    return bytes(out)


def decode_frame(wire):
    raw = cobs_decode(wire)
    if raw is None or len(raw) < 4:
        return None
    if crc16_ccitt_false(raw[:-2]) != struct.unpack("<H", raw[-2:])[0]:
        return None
    return raw[0], raw[1], raw[2:-2]


def parse_hello_ack(p):
    assert len(p) == 49, f"HELLO_ACK is 49 bytes, got {len(p)}"
    proto, fw_major, fw_minor, fw_patch = struct.unpack_from("<HBBB", p, 0)
    git = p[5:13]
    board, nx, ny, np_, nc, buf, period_us, rate, iters, latch = struct.unpack_from("<BBBBBHIHHB", p, 13)
    radius, counts, gain, offset, ratio = struct.unpack_from("<fIfff", p, 29)
    return dict(protocol=proto, firmware=(fw_major, fw_minor, fw_patch), git=git, board=board,
                max_nx=nx, max_ny=ny, max_np=np_, max_nc=nc, setpoint_buffer=buf,
                period_us=period_us, max_rate=rate, max_iterations=iters, latch=latch,
                radius=radius, counts_per_rev=counts, current_gain=gain, current_offset=offset,
                supply_ratio=ratio)


def parse_telemetry(p):
    assert len(p) == 56, f"TELEMETRY is 56 bytes, got {len(p)}"
    t, sample, mode = struct.unpack_from("<QIB", p, 0)
    (u,) = struct.unpack_from("<f", p, 13)
    (counts,) = struct.unpack_from("<i", p, 17)
    pos, speed, est_pos, est_speed, ref = struct.unpack_from("<5f", p, 21)
    iters, solve_us, flags, latch = struct.unpack_from("<HHHB", p, 41)
    current, supply = struct.unpack_from("<ff", p, 48)
    return dict(time_us=t, sample=sample, mode=mode, u=u, counts=counts, pos=pos, speed=speed,
                est_pos=est_pos, est_speed=est_speed, ref=ref, iterations=iters, solve_us=solve_us,
                flags=flags, latch=latch, current=current, supply=supply)


class Device:
    """motorlab-sim on a pty, opened raw; a reader thread decodes every frame it sends."""

    def __init__(self, exe, time_scale=1.0):
        args = [exe, "--time-scale", str(time_scale), "--until-stdin-closes"]
        self.proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        path = self.proc.stdout.readline().decode().strip()
        assert path.startswith("/dev/"), f"motorlab-sim prints the pty's path first, got {path!r}"
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.fd, termios.TCSANOW)  # no echo, no line editing: bytes as they come
        self.frames = []  # (host monotonic time, type, seq, payload)
        self.bad = 0
        self.lock = threading.Lock()
        self.seq = 0
        self.running = True
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        buf = bytearray()
        while self.running:
            r, _, _ = select.select([self.fd], [], [], 0.05)
            if not r:
                continue
            try:
                chunk = os.read(self.fd, 4096)
            except OSError:
                return
            now = time.monotonic()
            buf += chunk
            while b"\x00" in buf:
                i = buf.index(b"\x00")
                wire = bytes(buf[:i])
                del buf[:i + 1]
                if not wire:
                    continue
                f = decode_frame(wire)
                with self.lock:
                    if f is None:
                        self.bad += 1
                    else:
                        self.frames.append((now,) + f)

    def close(self):
        self.running = False
        self.reader.join(1)
        os.close(self.fd)
        self.proc.stdin.close()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()

    def write(self, data):
        while data:
            data = data[os.write(self.fd, data):]

    def next_seq(self):
        s = self.seq
        self.seq = (self.seq + 1) % 256
        return s

    def send(self, msg_type, payload=b"", seq=None):
        if seq is None:
            seq = self.next_seq()
        self.write(frame(msg_type, seq, payload))
        return seq

    def mark(self):
        with self.lock:
            return len(self.frames)

    def since(self, mark, msg_type=None):
        with self.lock:
            fs = self.frames[mark:]
        return [f for f in fs if msg_type is None or f[1] == msg_type]

    def wait(self, pred, timeout=2.0, mark=0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for f in self.since(mark):
                if pred(f):
                    return f
            time.sleep(0.005)
        return None

    def answer(self, seq, msg_type, mark, timeout=2.0):
        """The ACK or NACK of (seq, type) after mark: ('ack', None) / ('nack', (code, detail)) / None."""
        f = self.wait(lambda f: f[1] in (ACK, NACK) and f[3][0] == seq and f[3][1] == msg_type,
                      timeout, mark)
        if f is None:
            return None
        return ("ack", None) if f[1] == ACK else ("nack", (f[3][2], f[3][3]))

    def command(self, msg_type, payload=b"", timeout=2.0):
        m = self.mark()
        seq = self.send(msg_type, payload)
        return self.answer(seq, msg_type, m, timeout)

    def telemetry(self, mark=0):
        return [parse_telemetry(f[3]) for f in self.since(mark, TELEMETRY)]

    def last_telemetry(self, timeout=1.0):
        m = self.mark()
        f = self.wait(lambda f: f[1] == TELEMETRY, timeout, m)
        return parse_telemetry(f[3]) if f else None


def set_mode(mode, duty=0.0):
    return bytes([mode]) + f32(duty)


def set_telemetry(rate, decimation=1):
    return struct.pack("<HH", rate, decimation)


def set_model_2x2():
    # x = (position m, speed m/s): an integrator and a first-order speed, Ts = 20 ms.
    return bytes([2, 1, 2]) + f32(0.02) + f32(1.0, 0.02, 0.0, 0.9) + f32(0.0005, 0.05) + \
        f32(1.0, 0.0, 0.0, 1.0)


def set_mpc(np_=30, nc=4, wy=(1.0, 0.0), r=0.1, u=(-80.0, 80.0), du=(-20.0, 20.0), iters=60, tol=1e-5):
    return bytes([np_, nc]) + f32(wy[0], wy[1], r, u[0], u[1], du[0], du[1]) + bytes([0]) + \
        f32(-3.0, -6.0, 3.0, 6.0) + struct.pack("<H", iters) + f32(tol)


def set_estimator_sensorless():
    return bytes([0]) + f32(1e-4, 1e-6, 1e-2, 0.0, 0.0, 0.0) + f32(0.0, 0.0, 0.0, 0.02) + bytes([0])


def set_reference_step(amplitude=0.2):
    return bytes([0]) + f32(amplitude, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0) + struct.pack("<I", 0)


def start_excitation(seed=1, duration=5.0, amplitude=40.0):
    return bytes([0]) + struct.pack("<I", seed) + f32(duration, amplitude, 20.0, 0.0) + \
        struct.pack("<HHB", 2, 10, 9) + f32(0.1, 5.0, 5.0) + bytes([4]) + f32(0.0)


def set_limits(window, divergence=0.0):
    return f32(window, divergence)


def set_rig(radius=0.13, counts=2000, gain=0.045, offset=1.5, ratio=0.1):
    return f32(radius) + struct.pack("<I", counts) + f32(gain, offset, ratio)


def setpoint_chunk(start, samples):
    return struct.pack("<IB", start, len(samples)) + f32(*samples)


failures = []


def expect(ok, what):
    if not ok:
        failures.append(what)
        print(f"FAIL: {what}", flush=True)
    return ok


def heartbeats(dev, seconds, every=0.05):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        dev.send(HEARTBEAT)
        time.sleep(every)


def clear_when_at_rest(dev, timeout=4.0):
    """CLEAR_FAULT until the device re-arms (the wheel must come to rest first)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if dev.command(CLEAR_FAULT) == ("ack", None):
            return True
        time.sleep(0.05)
    return False


def hello_ack_after(dev, msg_type, payload):
    m = dev.mark()
    dev.send(msg_type, payload)
    f = dev.wait(lambda f: f[1] == HELLO_ACK, 1.0, m)
    return parse_hello_ack(f[3]) if f else None


def link_counters(dev):
    m = dev.mark()
    f = dev.wait(lambda f: f[1] == LINK_COUNTERS, 1.5, m)
    return struct.unpack("<7I", f[3]) if f else None


def fault_after(dev, mark, timeout=1.0):
    f = dev.wait(lambda f: f[1] == FAULT, timeout, mark)
    return (f[0],) + struct.unpack("<BBQf", f[3]) if f else None


def motion_after(dev, seconds=0.3):
    """The largest |u| and the encoder's travel over the next seconds of telemetry."""
    m = dev.mark()
    time.sleep(seconds)
    tl = dev.telemetry(m)
    if not tl:
        return None, None
    return max(abs(t["u"]) for t in tl), tl[-1]["counts"] - tl[0]["counts"]


def check_handshake(dev):
    ack = hello_ack_after(dev, HELLO, struct.pack("<H", PROTOCOL_VERSION))
    if not expect(ack is not None, "HELLO is answered with a HELLO_ACK"):
        return
    expect(ack["protocol"] == PROTOCOL_VERSION, f"HELLO_ACK protocol version 7, got {ack['protocol']}")
    expect(ack["period_us"] == 20000, f"HELLO_ACK control period 20000 us, got {ack['period_us']}")
    expect(ack["max_rate"] == 50, f"HELLO_ACK max telemetry rate 50 Hz, got {ack['max_rate']}")
    expect(1 <= ack["max_nx"] <= 6 and 1 <= ack["max_ny"] <= 2, f"HELLO_ACK nx/ny limits, got {ack}")
    expect(1 <= ack["max_nc"] <= min(ack["max_np"], 10) and ack["max_np"] <= 60,
           f"HELLO_ACK Np/Nc limits within the wire's (Np <= 60, Nc <= 10), got {ack}")
    expect(1 <= ack["max_iterations"] <= 80, f"HELLO_ACK max iterations, got {ack['max_iterations']}")
    expect(ack["latch"] == 0, f"a fresh device is armed (latch 0), got {ack['latch']}")
    expect(all(32 < c < 127 or c == 0 for c in ack["git"]), f"git hash is 8 ASCII chars, got {ack['git']}")
    expect(0.005 < ack["radius"] <= 2 and 1 <= ack["counts_per_rev"] <= 1 << 20 and
           ack["current_gain"] > 0 and 0 < ack["supply_ratio"] <= 1,
           f"HELLO_ACK's rig within SET_RIG's ranges, got {ack}")
    for version in (1, 6, 999):
        other = hello_ack_after(dev, HELLO, struct.pack("<H", version))
        expect(other is not None and other["protocol"] == PROTOCOL_VERSION,
               f"HELLO version {version} is answered with the device's own HELLO_ACK")
    expect(hello_ack_after(dev, GET_INFO, b"") is not None, "GET_INFO is answered with a HELLO_ACK")
    expect(dev.command(HEARTBEAT) == ("ack", None), "HEARTBEAT is ACKed")
    m = dev.mark()
    seq = dev.send(0x30)
    expect(dev.answer(seq, 0x30, m) == ("nack", (ERR_UNKNOWN_TYPE, 0)),
           "an unknown type is NACKed 'unknown type' with its seq and type")


def check_lengths(dev):
    valid = {HELLO: struct.pack("<H", 7), HEARTBEAT: b"", SET_MODE: set_mode(IDLE),
             SET_MODEL: set_model_2x2(), SET_MPC: set_mpc(), SET_ESTIMATOR: set_estimator_sensorless(),
             START_EXCITATION: start_excitation(), SET_REFERENCE: set_reference_step(),
             SETPOINT_CHUNK: setpoint_chunk(0, [0.1, 0.2]), SET_TELEMETRY: set_telemetry(50),
             GET_INFO: b"", CLEAR_FAULT: b"", SET_LIMITS: set_limits(0), SET_RIG: set_rig()}
    for msg_type, payload in valid.items():
        for wrong in ([payload[:-1]] if payload else []) + [payload + b"\x00"]:
            r = dev.command(msg_type, wrong)
            expect(r is not None and r[0] == "nack" and r[1][0] == ERR_BAD_LENGTH,
                   f"type 0x{msg_type:02X} with {len(wrong)} bytes instead of {len(payload)} is "
                   f"NACKed 'bad length' (2), got {r}")
    u, _ = motion_after(dev, 0.1)
    expect(u == 0.0, f"no bad-length frame drove the motor (max |u| {u})")


def check_ranges_and_states(dev):
    cases = [
        ("SET_MODE mode 9", SET_MODE, set_mode(9), ERR_OUT_OF_RANGE),
        ("SET_MODE duty NaN", SET_MODE, set_mode(OPEN_LOOP, NAN), ERR_NOT_FINITE),
        ("SET_MODE duty inf", SET_MODE, set_mode(OPEN_LOOP, INF), ERR_NOT_FINITE),
        ("SET_MODE duty 150 %", SET_MODE, set_mode(OPEN_LOOP, 150.0), ERR_OUT_OF_RANGE),
        ("SET_TELEMETRY decimation 0", SET_TELEMETRY, set_telemetry(50, 0), ERR_OUT_OF_RANGE),
        ("SET_MODEL Ts NaN", SET_MODEL, set_model_2x2()[:3] + f32(NAN) + set_model_2x2()[7:], ERR_NOT_FINITE),
        ("SET_MODEL A inf", SET_MODEL, set_model_2x2()[:7] + f32(INF) + set_model_2x2()[11:], ERR_NOT_FINITE),
        ("SET_MODEL Ts 10 ms (not the device's period)", SET_MODEL,
         set_model_2x2()[:3] + f32(0.01) + set_model_2x2()[7:], ERR_OUT_OF_RANGE),
        ("SET_MODEL nu 2", SET_MODEL, bytes([2, 2, 2]) + set_model_2x2()[3:], ERR_OUT_OF_RANGE),
        ("SET_LIMITS window NaN", SET_LIMITS, set_limits(NAN), ERR_NOT_FINITE),
        ("SET_LIMITS window -1", SET_LIMITS, set_limits(-1.0), ERR_OUT_OF_RANGE),
        ("SET_RIG radius 0", SET_RIG, set_rig(radius=0.0), ERR_OUT_OF_RANGE),
        ("SET_RIG counts 0", SET_RIG, set_rig(counts=0), ERR_OUT_OF_RANGE),
        ("SET_RIG counts 2^20+1", SET_RIG, set_rig(counts=(1 << 20) + 1), ERR_OUT_OF_RANGE),
        ("SET_RIG supply ratio 2", SET_RIG, set_rig(ratio=2.0), ERR_OUT_OF_RANGE),
        ("SET_RIG offset inf", SET_RIG, set_rig(offset=INF), ERR_NOT_FINITE),
        ("SET_ESTIMATOR kind 9", SET_ESTIMATOR, bytes([9]) + set_estimator_sensorless()[1:], ERR_OUT_OF_RANGE),
        ("SET_ESTIMATOR Kalman before any SET_MODEL", SET_ESTIMATOR,
         bytes([1]) + set_estimator_sensorless()[1:], ERR_WRONG_MODE),
        ("SET_MPC before any SET_MODEL", SET_MPC, set_mpc(), ERR_WRONG_MODE),
        ("SETPOINT_CHUNK without a streamed reference", SETPOINT_CHUNK, setpoint_chunk(0, [0.1]), ERR_WRONG_MODE),
        ("SETPOINT_CHUNK count 3 with 2 samples", SETPOINT_CHUNK,
         struct.pack("<IB", 0, 3) + f32(0.1, 0.2), ERR_BAD_LENGTH),
        ("SETPOINT_CHUNK sample NaN", SETPOINT_CHUNK, setpoint_chunk(0, [NAN]), ERR_NOT_FINITE),
        ("SETPOINT_CHUNK 51 samples", SETPOINT_CHUNK, setpoint_chunk(0, [0.1] * 51), ERR_OUT_OF_RANGE),
        ("SET_REFERENCE amplitude NaN", SET_REFERENCE,
         bytes([0]) + f32(NAN, 0, 0, 4, 0, 0, 0) + struct.pack("<I", 0), ERR_NOT_FINITE),
        ("SET_REFERENCE kind 9", SET_REFERENCE, bytes([9]) + set_reference_step()[1:], ERR_OUT_OF_RANGE),
        ("START_EXCITATION duration NaN", START_EXCITATION, start_excitation(duration=NAN), ERR_NOT_FINITE),
        ("SET_MODE closed loop without a model", SET_MODE, set_mode(CLOSED_LOOP), None),
    ]
    for name, msg_type, payload, code in cases:
        r = dev.command(msg_type, payload)
        if code is None:
            expect(r is not None and r[0] == "nack", f"{name} is NACKed, got {r}")
        else:
            expect(r is not None and r[0] == "nack" and r[1][0] == code,
                   f"{name} is NACKed with code {code}, got {r}")
    u, _ = motion_after(dev, 0.1)
    expect(u == 0.0, f"no refused command drove the motor (max |u| {u})")
    expect(dev.command(SET_ESTIMATOR, set_estimator_sensorless()) == ("ack", None),
           "SET_ESTIMATOR sensorless before any SET_MODEL is ACKed (version 7)")

    # MPC: each bad weight or bound refused, the good one built and reported.
    expect(dev.command(SET_MODEL, set_model_2x2()) == ("ack", None), "a valid 2-state SET_MODEL is ACKed")
    bad_mpc = [("all output weights 0", set_mpc(wy=(0.0, 0.0))), ("a negative weight", set_mpc(wy=(-1.0, 0.0))),
               ("a NaN weight", set_mpc(wy=(NAN, 0.0))), ("an inf weight", set_mpc(wy=(INF, 0.0))),
               ("R 0", set_mpc(r=0.0)), ("R NaN", set_mpc(r=NAN)), ("uMin > uMax", set_mpc(u=(50.0, -50.0))),
               ("u beyond 100 %", set_mpc(u=(-200.0, 200.0))), ("duMax < 0", set_mpc(du=(5.0, -5.0))),
               ("Np 0", set_mpc(np_=0)), ("Np above the device's", set_mpc(np_=51)),
               ("Nc above the device's", set_mpc(nc=7)), ("Nc > Np", set_mpc(np_=3, nc=4)),
               ("iterations above the device's", set_mpc(iters=81)), ("iterations 0", set_mpc(iters=0)),
               ("tolerance 0", set_mpc(tol=0.0)), ("tolerance NaN", set_mpc(tol=NAN))]
    for name, payload in bad_mpc:
        r = dev.command(SET_MPC, payload)
        expect(r is not None and r[0] == "nack" and r[1][0] in (ERR_OUT_OF_RANGE, ERR_NOT_FINITE, ERR_EXCEEDS)
               and r[1][1] != 0, f"SET_MPC with {name} is NACKed naming the field, got {r}")
    m = dev.mark()
    expect(dev.command(SET_MPC, set_mpc()) == ("ack", None), "a valid SET_MPC is ACKed")
    info = dev.wait(lambda f: f[1] == CONTROLLER_INFO, 1.0, m)
    if expect(info is not None, "CONTROLLER_INFO follows an accepted SET_MPC"):
        p = info[3]
        expect(tuple(p[:4]) == (2, 2, 30, 4) and len(p) == 6 + 4 * (2 * 2 + 2),
               f"CONTROLLER_INFO reports nx 2, ny 2, Np 30, Nc 4 and 6 + 4(2ny + nx) bytes, got {p.hex()}")


def check_driving_refusals(dev):
    expect(dev.command(SET_MODE, set_mode(OPEN_LOOP, 30.0)) == ("ack", None), "SET_MODE open loop 30 % is ACKed")
    heartbeats(dev, 0.1)
    for name, msg_type, payload in [("SET_MODEL", SET_MODEL, set_model_2x2()), ("SET_RIG", SET_RIG, set_rig()),
                                    ("SET_LIMITS", SET_LIMITS, set_limits(0)),
                                    ("SET_ESTIMATOR", SET_ESTIMATOR, set_estimator_sensorless())]:
        r = dev.command(msg_type, payload)
        expect(r == ("nack", (ERR_WRONG_MODE, 0)), f"{name} while driving is NACKed 'wrong mode', got {r}")
    expect(dev.command(SET_MODE, set_mode(OPEN_LOOP, -20.0)) == ("ack", None), "open loop in open loop changes the duty")
    t = dev.last_telemetry()
    expect(t is not None and t["u"] == -20.0, f"the new duty -20 % is applied, got {t and t['u']}")
    expect(dev.command(SET_MODE, set_mode(IDLE)) == ("ack", None), "SET_MODE idle is ACKed")
    time.sleep(0.05)
    t = dev.last_telemetry()
    expect(t["u"] == 0.0 and t["mode"] == IDLE, f"SET_MODE idle stops the motor, got {t}")


def check_stop_latches(dev):
    dev.command(SET_MODE, set_mode(OPEN_LOOP, 30.0))
    heartbeats(dev, 0.2)
    m = dev.mark()
    dev.send(STOP, b"\x01\x02\x03")  # a stray payload: STOP acts on its type alone
    fault = fault_after(dev, m)
    expect(fault is not None and fault[1] == ESTOP and fault[2] == OPEN_LOOP,
           f"STOP (with a stray payload) sends FAULT(e-stop, mode before open loop), got {fault}")
    t = dev.last_telemetry()
    expect(t["u"] == 0.0 and t["latch"] == ESTOP and t["flags"] & LATCHED_BIT,
           f"after STOP: u 0, latch e-stop, the latched flag, got {t}")
    # Every motion command is refused while latched, and nothing moves.
    for name, msg_type, payload in [("SET_MODE open loop", SET_MODE, set_mode(OPEN_LOOP, 50.0)),
                                    ("START_EXCITATION", START_EXCITATION, start_excitation()),
                                    ("SET_MODE closed loop", SET_MODE, set_mode(CLOSED_LOOP))]:
        r = dev.command(msg_type, payload)
        expect(r == ("nack", (ERROR_LATCHED, ESTOP)), f"{name} while latched is NACKed 'latched' (detail e-stop), got {r}")
    ack = hello_ack_after(dev, HELLO, struct.pack("<H", 7))
    expect(ack is not None and ack["latch"] == ESTOP, f"HELLO_ACK reports the latch, got {ack and ack['latch']}")
    r = dev.command(SET_MODE, set_mode(OPEN_LOOP, 50.0))
    expect(r == ("nack", (ERROR_LATCHED, ESTOP)), f"a HELLO does not clear the latch, got {r}")
    expect(dev.command(SET_REFERENCE, set_reference_step(0.5)) == ("ack", None), "configuration is taken while latched")
    expect(dev.command(SET_MODE, set_mode(IDLE)) == ("ack", None), "SET_MODE idle while latched is a no-op ACK")
    u, _ = motion_after(dev, 0.3)
    expect(u == 0.0, f"nothing drives the motor while latched (max |u| {u})")
    # STOP and a motion command in one write: the motion command finds the device latched.
    m = dev.mark()
    s_stop, s_mode = dev.next_seq(), dev.next_seq()
    dev.write(frame(STOP, s_stop, b"") + frame(SET_MODE, s_mode, set_mode(OPEN_LOOP, 50.0)))
    r = dev.answer(s_mode, SET_MODE, m)
    expect(r is not None and r[1] == (ERROR_LATCHED, ESTOP), f"SET_MODE right after STOP is NACKed 'latched', got {r}")
    expect(clear_when_at_rest(dev), "CLEAR_FAULT re-arms a latched device at rest")
    time.sleep(0.1)
    t = dev.last_telemetry()
    expect(t["mode"] == IDLE and t["u"] == 0.0 and t["latch"] == 0, f"CLEAR_FAULT leaves the device idle, got {t}")
    expect(dev.command(CLEAR_FAULT) == ("ack", None), "CLEAR_FAULT with nothing latched is ACKed")

    # CLEAR_FAULT while the wheel still turns is refused with the cause.
    dev.command(SET_MODE, set_mode(OPEN_LOOP, 60.0))
    heartbeats(dev, 0.4)
    s = dev.send(STOP)
    r = dev.command(CLEAR_FAULT)
    expect(r == ("nack", (ERR_FAULT_ACTIVE, ESTOP)), f"CLEAR_FAULT while the wheel moves is NACKed 'fault still active', got {r}")
    clear_when_at_rest(dev)
    # A STOP that repeats an earlier STOP (same seq, same bytes) still stops.
    dev.command(SET_MODE, set_mode(OPEN_LOOP, 30.0))
    heartbeats(dev, 0.1)
    m = dev.mark()
    dev.send(STOP, seq=s)
    fault = fault_after(dev, m)
    expect(fault is not None and fault[1] == ESTOP, f"a STOP repeating an earlier STOP's seq and bytes stops, got {fault}")
    clear_when_at_rest(dev)


def check_link_loss(dev):
    starts = [("open loop", OPEN_LOOP, lambda: dev.command(SET_MODE, set_mode(OPEN_LOOP, 20.0))),
              ("excitation", EXCITATION, lambda: dev.command(START_EXCITATION, start_excitation(duration=10.0))),
              ("closed loop", CLOSED_LOOP, lambda: dev.command(SET_MODE, set_mode(CLOSED_LOOP)))]
    dev.command(SET_REFERENCE, set_reference_step(0.2))
    for name, mode, start in starts:
        m = dev.mark()
        expect(start() == ("ack", None), f"{name} starts")
        heartbeats(dev, 0.15)
        last_write = time.monotonic()
        fault = fault_after(dev, m, 1.0)
        if expect(fault is not None, f"{name}: silence stops the motor with a FAULT"):
            expect(fault[1] == LINK_LOST and fault[2] == mode, f"{name}: FAULT(link lost, mode before), got {fault}")
            expect(240.0 <= fault[4] <= 260.0, f"{name}: the stop comes 240-260 ms after the last frame, FAULT says {fault[4]} ms")
            # The deadline is the device's (above); the host's clock adds the pty and this
            # process's scheduling, so it only checks that the FAULT arrives.
            expect(fault[0] - last_write < 0.6, f"{name}: the FAULT reaches the host, took {fault[0] - last_write:.3f} s")
            t = dev.last_telemetry()
            expect(t["u"] == 0.0 and t["latch"] == LINK_LOST, f"{name}: u 0 and latched 'link lost' after silence, got {t}")
        heartbeats(dev, 0.1)
        t = dev.last_telemetry()
        expect(t["latch"] == LINK_LOST and t["u"] == 0.0, f"{name}: frames after the loss do not re-arm the device, got {t}")
        dev.send(STOP)
        time.sleep(0.05)
        expect(dev.last_telemetry()["latch"] == LINK_LOST, "a STOP on a device latched by link loss keeps the first cause")
        clear_when_at_rest(dev)
    # Frames with a bad CRC are not valid frames: they do not hold the link.
    dev.command(SET_MODE, set_mode(OPEN_LOOP, 20.0))
    m = dev.mark()
    last_write = time.monotonic()
    while time.monotonic() - last_write < 0.5:
        bad = bytearray(frame(HEARTBEAT, dev.next_seq(), b""))
        bad[1] ^= 0x40
        dev.write(bytes(bad))
        time.sleep(0.02)
    fault = fault_after(dev, m, 0.1)
    expect(fault is not None and fault[1] == LINK_LOST and fault[4] <= 260.0,
           f"frames with a bad CRC do not keep the motor driven, got {fault}")
    clear_when_at_rest(dev)


def check_framing(dev):
    before = link_counters(dev)
    s = dev.next_seq()
    m = dev.mark()
    for byte in frame(HEARTBEAT, s, b""):
        dev.write(bytes([byte]))
        time.sleep(0.002)
    expect(dev.answer(s, HEARTBEAT, m) == ("ack", None), "a frame written byte by byte is answered")
    s1, s2 = dev.next_seq(), dev.next_seq()
    m = dev.mark()
    dev.write(frame(HEARTBEAT, s1, b"") + frame(SET_TELEMETRY, s2, set_telemetry(50)))
    expect(dev.answer(s1, HEARTBEAT, m) == ("ack", None) and dev.answer(s2, SET_TELEMETRY, m) == ("ack", None),
           "two frames in one write are both answered")
    s1, s2 = dev.next_seq(), dev.next_seq()
    m = dev.mark()
    dev.write(b"\x00\x00" + frame(HEARTBEAT, s1, b"") + b"\x55\xAA\x13\x37\x00\x00\x00" + frame(HEARTBEAT, s2, b""))
    expect(dev.answer(s1, HEARTBEAT, m) == ("ack", None) and dev.answer(s2, HEARTBEAT, m) == ("ack", None),
           "idle zeros and a garbage frame between frames do not lose the good ones")
    s = dev.next_seq()
    m = dev.mark()
    bad = bytearray(frame(SET_MODE, s, set_mode(OPEN_LOOP, 30.0)))
    bad[3] ^= 0x01
    dev.write(bytes(bad))
    time.sleep(0.15)
    expect(dev.answer(s, SET_MODE, m, 0.05) is None, "a frame with a bad CRC is not answered")
    expect(dev.last_telemetry()["mode"] == IDLE, "a SET_MODE with a bad CRC is not executed")
    s = dev.next_seq()
    m = dev.mark()
    dev.write(b"\xFF" + b"\x07" * 300 + b"\x00" + frame(HEARTBEAT, s, b""))
    expect(dev.answer(s, HEARTBEAT, m) == ("ack", None), "after an over-long frame the next frame is answered")
    rng = random.Random(7)
    s = dev.next_seq()
    m = dev.mark()
    dev.write(bytes(rng.randrange(256) for _ in range(20000)) + b"\x00" + frame(HEARTBEAT, s, b""))
    expect(dev.answer(s, HEARTBEAT, m) == ("ack", None), "after 20000 random bytes the next frame is answered")
    expect(dev.last_telemetry()["mode"] == IDLE, "noise does not start the motor")
    longest = bytes((i % 255) + 1 for i in range(252))
    m = dev.mark()
    s = dev.send(0x7E, longest)
    expect(dev.answer(s, 0x7E, m) == ("nack", (ERR_UNKNOWN_TYPE, 0)), "a 259-byte frame (252-byte payload) is decoded")
    raw = bytes([HEARTBEAT, 99]) + b"\x01" * 253
    raw += struct.pack("<H", crc16_ccitt_false(raw))
    m = dev.mark()
    dev.write(cobs_encode(raw) + b"\x00")
    expect(dev.answer(99, HEARTBEAT, m, 0.3) is None, "a 257-byte decoded frame (over 256) is dropped")
    after = link_counters(dev)
    if expect(before is not None and after is not None, "LINK_COUNTERS comes once a second"):
        expect(after[1] > before[1], f"LINK_COUNTERS counts the CRC error ({before[1]} -> {after[1]})")
        expect(after[2] > before[2], f"LINK_COUNTERS counts the framing errors ({before[2]} -> {after[2]})")
    # A forward jump of the sequence counts the skipped frames as lost.
    dev.seq = (dev.seq + 10) % 256
    expect(dev.command(HEARTBEAT) == ("ack", None), "a frame after a seq gap is answered")
    later = link_counters(dev)
    expect(later is not None and after is not None and later[5] - after[5] == 10,
           f"a gap of 10 seq numbers counts 10 lost frames ({after and after[5]} -> {later and later[5]})")


def check_repeats(dev):
    # Same seq, same bytes, within 16 frames: answered again, not executed again.
    s_idle = dev.send(SET_MODE, set_mode(IDLE))
    dev.command(SET_MODE, set_mode(OPEN_LOOP, 30.0))
    m = dev.mark()
    dev.send(SET_MODE, set_mode(IDLE), seq=s_idle)
    expect(dev.answer(s_idle, SET_MODE, m) == ("ack", None), "a repeated frame is answered again")
    time.sleep(0.05)
    expect(dev.last_telemetry()["mode"] == OPEN_LOOP, "a repeat (same seq, same bytes) is not executed again")
    dev.command(SET_MODE, set_mode(IDLE))
    # The window: the 16th frame after the command is a repeat, the 17th a new command.
    for frames_after, executed in ((16, False), (17, True)):
        s_idle = dev.send(SET_MODE, set_mode(IDLE))
        dev.command(SET_MODE, set_mode(OPEN_LOOP, 30.0))
        for _ in range(frames_after - 2):
            dev.send(HEARTBEAT)
        dev.send(SET_MODE, set_mode(IDLE), seq=s_idle)
        time.sleep(0.08)
        mode = dev.last_telemetry()["mode"]
        expect((mode == IDLE) == executed, f"the same SET_MODE idle as the {frames_after}th frame after it is "
               f"{'executed' if executed else 'answered, not executed'}; mode {mode}")
        dev.command(SET_MODE, set_mode(IDLE))
    # Same seq, other bytes: a new command.
    dev.command(SET_MODE, set_mode(OPEN_LOOP, 30.0))
    s = dev.seq - 1
    dev.send(SET_MODE, set_mode(IDLE), seq=s)
    time.sleep(0.08)
    expect(dev.last_telemetry()["mode"] == IDLE, "a frame with a repeated seq but other bytes is executed")
    # The host's seq wrapped: the same SET_MODE idle 256 frames later stops the motor.
    s_idle = dev.send(SET_MODE, set_mode(IDLE))
    dev.command(SET_MODE, set_mode(OPEN_LOOP, 30.0))
    while dev.seq != s_idle:
        dev.send(HEARTBEAT)
    dev.send(SET_MODE, set_mode(IDLE))
    time.sleep(0.08)
    expect(dev.last_telemetry()["mode"] == IDLE, "SET_MODE idle identical to one 256 frames earlier stops the motor")


def check_burst(dev):
    dev.command(SET_MODE, set_mode(OPEN_LOOP, 20.0))
    count = 3000
    seqs = [dev.next_seq() for _ in range(count)]
    s_stop = dev.next_seq()
    m = dev.mark()
    dev.write(b"".join(frame(HEARTBEAT, s, b"") for s in seqs) + frame(STOP, s_stop, b""))
    fault = fault_after(dev, m, 3.0)
    expect(fault is not None and fault[1] == ESTOP, f"a STOP after {count} heartbeats in one write stops, FAULT {fault}")
    time.sleep(0.1)
    answers = len(dev.since(m, ACK))
    counters = link_counters(dev)
    dropped = counters[6] if counters else 0
    expect(answers + dropped >= count + 1,
           f"each of {count + 1} frames in a burst is answered or counted as not sent: {answers} ACKs, {dropped} counted")
    t = dev.last_telemetry()
    expect(t["u"] == 0.0 and t["latch"] == ESTOP, f"the burst's STOP latched the device, got {t}")
    clear_when_at_rest(dev)


def check_telemetry(dev):
    expect(dev.command(SET_TELEMETRY, set_telemetry(50)) == ("ack", None), "SET_TELEMETRY 50 Hz is ACKed")
    m = dev.mark()
    time.sleep(1.0)
    frames = dev.since(m)
    tl = [parse_telemetry(f[3]) for f in frames if f[1] == TELEMETRY]
    expect(40 <= len(tl) <= 60, f"about 50 TELEMETRY a second at 50 Hz, got {len(tl)}")
    expect(all(b["time_us"] - a["time_us"] == 20000 and b["sample"] - a["sample"] == 1 for a, b in zip(tl, tl[1:])),
           "TELEMETRY at 50 Hz: every sample, 20 ms apart")
    expect(all((b[2] - a[2]) % 256 == 1 for a, b in zip(frames, frames[1:])), "the device's seq has no gaps")
    for rate, decimation, step in ((7, 1, 7), (7, 3, 21), (1000, 1, 1)):
        dev.command(SET_TELEMETRY, set_telemetry(rate, decimation))
        m = dev.mark()
        time.sleep(0.2 + step * PERIOD_S * 2)
        tl = dev.telemetry(m)
        expect(len(tl) >= 2 and all(b["sample"] - a["sample"] == step for a, b in zip(tl, tl[1:])),
               f"SET_TELEMETRY {rate} Hz x{decimation}: a TELEMETRY every {step} periods, got "
               f"{[b['sample'] - a['sample'] for a, b in zip(tl, tl[1:])]}")
    dev.command(SET_TELEMETRY, set_telemetry(0))
    m = dev.mark()
    time.sleep(0.2)
    expect(not dev.telemetry(m), "SET_TELEMETRY 0 turns TELEMETRY off")
    dev.command(SET_TELEMETRY, set_telemetry(50))

    for radius, counts in ((0.13, 2000), (0.05, 4096)):
        expect(dev.command(SET_RIG, set_rig(radius=radius, counts=counts)) == ("ack", None), f"SET_RIG {radius} m is ACKed")
        ack = hello_ack_after(dev, GET_INFO, b"")
        expect(ack is not None and abs(ack["radius"] - radius) < 1e-6 and ack["counts_per_rev"] == counts,
               f"HELLO_ACK reports the rig in force ({radius} m, {counts} counts)")
        m = dev.mark()
        dev.command(SET_MODE, set_mode(OPEN_LOOP, 40.0))
        heartbeats(dev, 0.5)
        dev.command(SET_MODE, set_mode(IDLE))
        run = [t for t in dev.telemetry(m) if t["mode"] == OPEN_LOOP]
        if not expect(len(run) > 10, "TELEMETRY during an open-loop run"):
            continue
        expect(all(t["u"] == 40.0 for t in run), "open loop applies its duty (u = 40 %)")
        expect(run[-1]["counts"] > run[0]["counts"] and run[-1]["pos"] > 0.05,
               f"a positive duty moves the wheel forward ({run[0]['counts']} -> {run[-1]['counts']} counts)")
        m_per_count = 2 * 3.141592653589793 * radius / counts
        start_counts = run[0]["counts"] - run[0]["pos"] / m_per_count
        expect(all(abs((t["counts"] - start_counts) * m_per_count - t["pos"]) < 1e-4 for t in run),
               "measured position = counts from the run's start x 2 pi r / counts per rev")
        expect(all(abs((b["pos"] - a["pos"]) / PERIOD_S - b["speed"]) < 1e-3 for a, b in zip(run, run[1:])),
               "measured speed = the period's change of position / 20 ms")
        expect(all(t["supply"] > 1.0 and t["current"] == t["current"] for t in run),
               "current and supply are read (finite, a supply above 1 V)")
        time.sleep(1.0)  # the wheel coasts to rest before the next rig
    dev.command(SET_RIG, set_rig())


def check_position_window(dev):
    expect(dev.command(SET_LIMITS, set_limits(0.3)) == ("ack", None), "SET_LIMITS 0.3 m is ACKed at rest")
    m = dev.mark()
    dev.command(SET_MODE, set_mode(OPEN_LOOP, 40.0))
    end = time.monotonic() + 2.0
    fault = None
    while fault is None and time.monotonic() < end:
        dev.send(HEARTBEAT)
        fault = fault_after(dev, m, 0.05)
    expect(fault is not None and fault[1] == POSITION_WINDOW and 0.3 <= fault[4] < 0.4,
           f"leaving a 0.3 m window stops with FAULT(position window, the position), got {fault}")
    t = dev.last_telemetry()
    expect(t["u"] == 0.0 and t["latch"] == POSITION_WINDOW, f"u 0 and latched after the window, got {t}")
    clear_when_at_rest(dev)
    dev.command(SET_LIMITS, set_limits(0.0))


def check_closed_loop(dev):
    # The rig's wheel as a stranger would measure it: 30 % drives about 1.65 m/s, time constant
    # about 0.3 s: x = (position, speed), speed+ = 0.936 speed + 0.0035 u.
    model = bytes([2, 1, 2]) + f32(0.02) + f32(1.0, 0.02, 0.0, 0.936) + f32(0.0, 0.0035) + \
        f32(1.0, 0.0, 0.0, 1.0)
    kalman = bytes([1]) + f32(1e-3, 1e-6, 1e-2, 0.0, 0.0, 0.0) + f32(0.0, 0.0, 0.0, 0.02) + bytes([0])
    expect(dev.command(SET_ESTIMATOR, set_estimator_sensorless()) == ("ack", None), "sensorless before a new model")
    m = dev.mark()
    expect(dev.command(SET_MODEL, model) == ("ack", None), "the rig's model is ACKed")
    expect(dev.wait(lambda f: f[1] == CONTROLLER_INFO, 1.0, m) is not None,
           "CONTROLLER_INFO follows a SET_MODEL with an MPC loaded")
    expect(dev.command(SET_ESTIMATOR, kalman) == ("ack", None), "a Kalman estimator on the model is ACKed")
    expect(dev.command(SET_MPC, set_mpc(r=0.05, u=(-60.0, 60.0), du=(-20.0, 20.0))) == ("ack", None),
           "SET_MPC with 60 % and 20 %/period bounds is ACKed")
    expect(dev.command(SET_REFERENCE, set_reference_step(0.5)) == ("ack", None), "a 0.5 m step reference is ACKed")
    m = dev.mark()
    expect(dev.command(SET_MODE, set_mode(CLOSED_LOOP)) == ("ack", None), "closed loop starts")
    heartbeats(dev, 3.0)
    run = [t for t in dev.telemetry(m) if t["mode"] == CLOSED_LOOP]
    dev.command(SET_MODE, set_mode(IDLE))
    if not expect(len(run) > 100, f"TELEMETRY through a 3 s closed-loop run, got {len(run)}"):
        return
    expect(all(abs(t["u"]) <= 60.0 for t in run), "the closed-loop duty obeys SET_MPC's 60 % bound")
    expect(all(abs(b["u"] - a["u"]) <= 20.0 + 1e-3 for a, b in zip(run, run[1:])),
           "the closed-loop duty moves at most SET_MPC's 20 % a period")
    expect(all(t["flags"] & MODEL_AND_MPC_LOADED == MODEL_AND_MPC_LOADED for t in run),
           "TELEMETRY flags the model and the MPC as loaded (bits 9, 10)")
    expect(abs(run[-1]["ref"] - 0.5) < 1e-6, f"TELEMETRY's reference is the step's 0.5 m, got {run[-1]['ref']}")
    expect(abs(run[-1]["pos"] - 0.5) < 0.05, f"the wheel lands within 5 cm of the 0.5 m step in 3 s, at {run[-1]['pos']:.3f} m")
    time.sleep(0.5)


def check_time_scale(exe):
    """At --time-scale 10 the deadline stretches to 10 x 300 ms of device time (core/protocol/README.md)."""
    dev = Device(exe, 10.0)
    try:
        dev.command(SET_MODE, set_mode(OPEN_LOOP, 20.0))
        m = dev.mark()
        heartbeats(dev, 0.5, every=0.1)
        expect(not dev.since(m, FAULT), "at time scale 10, heartbeats every 100 ms of wall time hold the link")
        last_write = time.monotonic()
        fault = fault_after(dev, m, 1.0)
        # 300 ms stretched by the scale, less the two-period guard: about 296 ms of wall time,
        # which the host's own clock cannot resolve on a loaded machine; the device's count can.
        expect(fault is not None and fault[1] == LINK_LOST and 2900.0 <= fault[4] <= 3000.0,
               f"at time scale 10 silence stops the motor 10 x 300 ms of device time after the last frame, less the guard, got {fault}")
        expect(fault is None or fault[0] - last_write < 0.6, f"the FAULT reaches the host, got {fault}")
    finally:
        dev.close()


def main():
    exe = sys.argv[1]
    started = time.monotonic()
    dev = Device(exe, 1.0)
    try:
        for check in (check_handshake, check_lengths, check_ranges_and_states, check_driving_refusals,
                      check_stop_latches, check_link_loss, check_framing, check_repeats, check_burst,
                      check_telemetry, check_position_window, check_closed_loop):
            t0 = time.monotonic()
            check(dev)
            print(f"{check.__name__}: {time.monotonic() - t0:.1f} s", flush=True)
    finally:
        dev.close()
    check_time_scale(exe)
    print(f"{len(failures)} failure(s) in {time.monotonic() - started:.1f} s")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

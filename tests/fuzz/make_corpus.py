#!/usr/bin/env python3
"""Seed corpus for fuzz_decoder: valid frames of every message type, both input modes.

Usage: make_corpus.py OUTDIR. Frames are built from the spec by tests/core/protocol/wire_spec.py
(COBS + CRC-16/CCITT-FALSE), as the golden frames are.
"""
import os
import struct
import sys

# The framing is the golden frames' (tests/core/protocol/wire_spec.py).
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "core", "protocol"))
from wire_spec import f32, frame  # noqa: E402

payloads = {
    "hello": (0x01, struct.pack("<H", 5)),
    "heartbeat": (0x02, b""),
    "stop": (0x03, b""),
    "set_mode": (0x04, bytes([1]) + f32(25.0)),
    "set_model": (0x05, bytes([2, 1, 2]) + f32(0.02, 1, 0.02, 0, 0.9, 0.001, 0.05, 1, 0, 0, 1)),
    "set_mpc": (0x06, bytes([30, 4]) + f32(1, 0, 0.1, -100, 100, -100, 100) + bytes([1]) +
                f32(-3, -6, 3, 6) + struct.pack("<H", 100) + f32(1e-4)),
    "set_estimator": (0x07, bytes([3]) + f32(1e-4, 1e-6, 1e-2, 2, 2.5, -2.4, 0.6, 1.5e-3, 3.9, 0.02) +
                      bytes([1])),
    "start_excitation": (0x08, bytes([0]) + struct.pack("<I", 42) + f32(60, 60, 15, 0) +
                         struct.pack("<HHB", 5, 25, 9) + f32(0.1, 5, 10) + bytes([5]) + f32(1.5)),
    "set_reference": (0x09, bytes([1]) + f32(2, 0, 0, 10, 0.5, 2, 3) + struct.pack("<I", 0)),
    "setpoint_chunk": (0x0A, struct.pack("<IB", 0, 4) + f32(0, 0.5, 1.0, 1.5)),
    "set_telemetry": (0x0B, struct.pack("<HH", 50, 1)),
    "get_info": (0x0C, b""),
    "clear_fault": (0x0D, b""),
    "set_limits": (0x0E, f32(2.5, 0.3)),
    "set_rig": (0x0F, f32(0.05) + struct.pack("<I", 4096) + f32(0.09, 1.5, 0.125)),
    "hello_ack": (0x81, struct.pack("<HBBB", 5, 0, 2, 0) + b"abcdef12" + bytes([3, 6, 2, 50, 6]) +
                  struct.pack("<HIHHB", 256, 20000, 50, 100, 2) + f32(0.13) +
                  struct.pack("<I", 2000) + f32(0.045, 1.5, 0.1)),
    "ack": (0x82, bytes([5, 0x04])),
    "nack": (0x83, bytes([5, 0x42, 1, 0])),
    "nack_latched": (0x83, bytes([6, 0x04, 13, 2])),
    "telemetry": (0x84, struct.pack("<QIB", 1000, 1, 3) + f32(12.5) + struct.pack("<i", 100) +
                  f32(0.04, 0.5, 0.04, 0.5, 0.05) + struct.pack("<HHHB", 3, 20, 0x80, 5) +
                  f32(1.25, 23.9)),
    "fault": (0x85, bytes([1, 3]) + struct.pack("<Q", 300000) + f32(300)),
    "log": (0x86, bytes([1]) + b"hello from the device"),
    "controller_info": (0x87, bytes([2, 2, 30, 4]) + struct.pack("<H", 16) + f32(0.7, 0, 12, -3, 0.7, 0)),
    "link_counters": (0x88, struct.pack("<7I", 1000, 1, 2, 3, 4, 5, 6)),
}

out_dir = sys.argv[1]
os.makedirs(out_dir, exist_ok=True)
stream = bytearray()
for seq, (name, (t, payload)) in enumerate(payloads.items()):
    wire = frame(t, seq, payload)
    stream += wire
    # Mode 0 (even first byte): a byte stream; byte 1 sets the chunk size.
    with open(os.path.join(out_dir, f"stream_{name}"), "wb") as fh:
        fh.write(bytes([0, 63]) + wire)
    # Mode 1 (odd first byte): type, seq, payload, framed by the target with a good CRC.
    with open(os.path.join(out_dir, f"raw_{name}"), "wb") as fh:
        fh.write(bytes([1, t, seq]) + payload)
with open(os.path.join(out_dir, "stream_all"), "wb") as fh:
    fh.write(bytes([0, 7]) + stream)
with open(os.path.join(out_dir, "stream_garbage"), "wb") as fh:
    fh.write(bytes([2, 0]) + b"\x13\x37\x42" + stream[:40] + b"\x00\x00" + bytes(range(1, 255)))

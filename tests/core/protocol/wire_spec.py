"""The wire format's framing, written from the spec in DESIGN.md, not from our code, for the
scripts that build frames (golden_frames.py, tests/fuzz/make_corpus.py): CRC-16/CCITT-FALSE
from Python's own binascii.crc_hqx and canonical COBS, each checked against published values.
"""
import binascii
import struct


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: polynomial 0x1021, initial value 0xFFFF, no reflection, no xor-out."""
    return binascii.crc_hqx(data, 0xFFFF)


def cobs_encode(data: bytes) -> bytes:
    """Canonical COBS (Cheshire & Baker): blocks of at most 254 data bytes."""
    out = bytearray()
    block = bytearray()
    for i, byte in enumerate(data):
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block = bytearray()
        else:
            block.append(byte)
            if len(block) == 254:
                out.append(0xFF)
                out += block
                block = bytearray()
                if i == len(data) - 1:
                    return bytes(out)  # a full last block needs no trailing code
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def frame(msg_type: int, seq: int, payload: bytes) -> bytes:
    """type, seq, payload and the CRC (little-endian), COBS-encoded, then the 0x00 delimiter."""
    raw = bytes([msg_type, seq]) + payload
    raw += struct.pack("<H", crc16_ccitt_false(raw))
    assert len(raw) <= 256
    return cobs_encode(raw) + b"\x00"


def f32(*xs) -> bytes:
    """IEEE-754 binary32, little-endian, one after another."""
    return b"".join(struct.pack("<f", x) for x in xs)


# Self-checks against published values (the CRC catalogue's check value; COBS paper examples).
assert crc16_ccitt_false(b"123456789") == 0x29B1
assert cobs_encode(b"\x00") == b"\x01\x01"
assert cobs_encode(b"\x11\x22\x00\x33") == b"\x03\x11\x22\x02\x33"
assert cobs_encode(bytes(range(1, 255))) == b"\xff" + bytes(range(1, 255))
assert cobs_encode(bytes(range(1, 256))) == b"\xff" + bytes(range(1, 255)) + b"\x02\xff"

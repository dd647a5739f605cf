"""The plain-CDR codec on its own (no ROS): layout, alignment, both byte orders, bad bytes.

The cross-check against rclpy's own serializer is in test_conversions.py.
"""
import struct

import numpy as np
import pytest

from fleet_common.cdr import CdrError, StampedEncoder, decode_stamped

RNG = np.random.default_rng(11)


def hand_encoded(endian: str, t_ns: int, strings, doubles) -> bytes:
    """Plain CDR written field by field from the rules (independent of StampedEncoder)."""
    body = bytearray(struct.pack(endian + 'iI', *divmod(t_ns, 1_000_000_000)))
    for text in strings:
        raw = text.encode() + b'\x00'
        body += bytes(-len(body) % 4) + struct.pack(endian + 'I', len(raw)) + raw
    body += bytes(-len(body) % 8)
    for value in doubles:
        body += struct.pack(endian + 'd', value)
    return (b'\x00\x01\x00\x00' if endian == '<' else b'\x00\x00\x00\x00') + bytes(body)


@pytest.mark.parametrize('strings', [('',), ('a',), ('abc',), ('abcd',), ('world_ned',),
                                     ('world_ned', 'auv0/base_link_frd'), ('x' * 7, 'y' * 8),
                                     ('auv12/base_link_frd',)])
@pytest.mark.parametrize('n_doubles', [1, 6, 85])
def test_encoder_matches_the_layout_rules(strings, n_doubles):
    doubles = RNG.normal(size=n_doubles)
    t_ns = 1_234_567_890_123
    data = StampedEncoder(strings, n_doubles).encode(t_ns, doubles)
    assert data == hand_encoded('<', t_ns, strings, doubles)


@pytest.mark.parametrize('endian', ['<', '>'])
@pytest.mark.parametrize('strings', [('world_ned',), ('a', 'bc'), ('world_ned', 'auv0/base_link_frd')])
def test_decode_reads_both_byte_orders(endian, strings):
    doubles = RNG.normal(size=6)
    data = hand_encoded(endian, 5_100_000_001, strings, doubles)
    t_ns, got_strings, got = decode_stamped(data, len(strings), 6)
    assert t_ns == 5_100_000_001
    assert got_strings == tuple(s.encode() for s in strings)
    np.testing.assert_array_equal(got, doubles)


def test_round_trip_keeps_every_bit_including_non_finite_values():
    doubles = np.array([0.0, -0.0, 1e-308, np.inf, -np.inf, np.nan])
    encoder = StampedEncoder(('world_ned',), 6)
    _, _, got = decode_stamped(encoder.encode(0, doubles), 1, 6)
    assert got.tobytes() == doubles.tobytes()


def test_encoder_reuses_its_buffer_but_returns_independent_bytes():
    encoder = StampedEncoder(('f',), 3)
    first = encoder.encode(1, [1.0, 2.0, 3.0])
    second = encoder.encode(2, [4.0, 5.0, 6.0])
    assert decode_stamped(first, 1, 3)[2].tolist() == [1.0, 2.0, 3.0]
    assert decode_stamped(second, 1, 3)[0] == 2


GOOD = hand_encoded('<', 7, ('world_ned', 'auv0/base_link_frd'), np.arange(6.0))


@pytest.mark.parametrize('data, reason', [
    (b'', 'too short'),
    (GOOD[:10], 'too short'),
    (b'\x00\x07\x00\x00' + GOOD[4:], 'unsupported CDR encapsulation 0x0007'),
    (b'\x01\x01\x00\x00' + GOOD[4:], 'unsupported CDR encapsulation 0x0101'),
    (GOOD[:-1], 'shorter than its 6 float64'),
    (GOOD[:30], 'ends inside a string length'),
    (GOOD[:40], 'does not fit'),
    (GOOD[:12] + struct.pack('<I', 10_000) + GOOD[16:], 'string length 10000 does not fit'),
    (GOOD[:12] + struct.pack('<I', 0) + GOOD[16:], 'string length 0'),
    (GOOD[:12 + 4 + 9] + b'X' + GOOD[12 + 4 + 10:], 'not NUL-terminated'),
])
def test_malformed_bytes_raise_with_the_reason(data, reason):
    with pytest.raises(CdrError, match=reason):
        decode_stamped(data, 2, 6)


def test_trailing_one_byte_fields_follow_the_doubles_unaligned():
    data = StampedEncoder(('ab',), 2, n_octets=3).encode(3, [1.0, 2.0], b'\x01\x00\x01')
    assert data == hand_encoded('<', 3, ('ab',), [1.0, 2.0]) + b'\x01\x00\x01'
    with pytest.raises(ValueError, match='need 3 one-byte fields'):
        StampedEncoder(('ab',), 2, n_octets=3).encode(3, [1.0, 2.0], b'\x01')

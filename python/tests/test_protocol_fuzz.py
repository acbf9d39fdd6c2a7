"""The Python decoder survives mangled and hostile input: a DecodeError or a message that holds
the spec's invariants, never another exception. VRP_FUZZ_ITERATIONS overrides the count."""
import math
import os
import random
from pathlib import Path

from vrprop import protocol

VECTORS = Path(__file__).resolve().parents[2] / "protocol" / "vectors"
BOUNDARY = (0x00, 0x01, 0x7F, 0x80, 0xFE, 0xFF)


def mutate(rng: random.Random, corpus: list[bytes]) -> bytes:
    """Bit flips, boundary bytes, length-field rewrites, truncation, extension and splicing."""
    m = bytearray(rng.choice(corpus))
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(7)
        if op == 0 and m:
            m[rng.randrange(len(m))] ^= 1 << rng.randrange(8)
        elif op == 1 and m:
            m[rng.randrange(len(m))] = rng.choice(BOUNDARY)
        elif op == 2 and m:
            m[rng.randrange(len(m))] = rng.randrange(256)
        elif op == 3:
            del m[rng.randrange(len(m) + 1):]
        elif op == 4:
            m += bytes(rng.randrange(256) for _ in range(rng.randrange(16)))
        elif op == 5 and len(m) >= 4:
            at, width = rng.randrange(len(m) - 3), rng.choice((2, 4))
            v = rng.getrandbits(32) if rng.random() < 0.5 else 0xFFFFFFFF >> rng.randrange(32)
            m[at:at + width] = v.to_bytes(4, "little")[:width]
        elif op == 6:
            other = rng.choice(corpus)
            m = m[:rng.randrange(len(m) + 1)] + other[rng.randrange(len(other) + 1):]
    return bytes(m)


def check_state_invariants(s) -> None:
    """What a PropState record and a CameraPose both hold (protocol/README.md §5's value rules)."""
    assert all(math.isfinite(p) for p in s.position)
    assert abs(math.sqrt(sum(q * q for q in s.orientation)) - 1) <= 1e-3
    assert 0 <= s.confidence <= 1


def check_invariants(message) -> int:
    """Holds every state of the message to the value rules; returns how many PropState records it held."""
    records = getattr(message, "records", None)
    held = 0
    for r in [message] if records is None else records:
        check_state_invariants(r)
        if isinstance(r, protocol.CameraPose):
            continue
        assert all(0 <= w <= 1 for w in r.weights)
        assert 1 <= len(r.prop_id) <= 64 and len(r.weights) <= 1024
        held += 1
    return held


def test_mutated_vectors_never_break_the_decoder():
    n = int(os.environ.get("VRP_FUZZ_ITERATIONS", 100_000))
    corpus = [p.read_bytes() for p in sorted(VECTORS.glob("*.bin"))]
    rng = random.Random(0x5652504D)
    accepted = rejected = cameras = records = 0
    for _ in range(n):
        data = mutate(rng, corpus)
        try:
            message = protocol.decode(data)
        except protocol.DecodeError as e:
            assert str(e).startswith(e.code.value + ":")
            rejected += 1
            continue
        records += check_invariants(message)
        cameras += isinstance(message, protocol.CameraPose)
        # What was accepted re-encodes to a message that decodes to the same values.
        assert protocol.decode(protocol.encode(message)) == message
        accepted += 1
    assert rejected > n // 2 and accepted > 0
    assert cameras > 0, "mutated camera poses must reach the invariants too"
    assert records > 0, "mutated prop states must reach the record rules too"

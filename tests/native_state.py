"""The serialized state of the native FMUs as items, and corruptions of it that pass the checksum.

The format (components/native/fmi2_layer.h), little-endian::

    "IDOBFUZZ" | u64 format | u64 guid length | guid | u64 payload length |
    payload | u64 FNV-1a 64 of everything before it

The payload is tagged items: a tag byte (``R`` Real, ``I`` Integer, ``B``
Boolean) and 8 bytes. :func:`items` reads them, :func:`pack` writes a state
again with its lengths and checksum repaired, and :func:`mutate` applies one
structure-aware corruption (an item's value or tag, a count and the entries
it counts, an item dropped or repeated, a header length), so that the
corrupted state gets past the checksum and reaches the item parser
(tests/fmi_fuzz.py, tests/test_state_invariants.py). Standard library only.
"""

from __future__ import annotations

import math
import struct

MAGIC = b"IDOBFUZZ"
#: the format the FMUs write (fmi2_layer.h STATE_FORMAT)
FORMAT = 2
#: payload items before the inputs: fmi_state, start_time, time (format 2: no stop time)
HEADER_ITEMS = 3
#: the index of the time item in the payload
TIME_ITEM = 2
#: refusals of the native layer before the checksum has been checked (fmi2_layer.c restore)
BEFORE_CHECKSUM = ("are not a serialized state", "the state has format", "header announces",
                   "saved by another FMU", "checksum does not match")
TAGS = b"RIB"


def is_native(data: bytes) -> bool:
    return data[:8] == MAGIC


def fnv1a(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for byte in data:
        h = ((h ^ byte) * 0x100000001B3) & (2**64 - 1)
    return h


def items(data: bytes) -> tuple[bytes, list[tuple[int, int]]]:
    """(guid, [(tag, 64-bit value), ...]) of a well-formed state."""
    (guid_length,) = struct.unpack_from("<Q", data, 16)
    guid = data[24:24 + guid_length]
    start = 24 + guid_length + 8
    payload = data[start:len(data) - 8]
    return guid, [(payload[k], struct.unpack_from("<Q", payload, k + 1)[0])
                  for k in range(0, len(payload) - len(payload) % 9, 9)]


def pack(guid: bytes, entries, guid_length: int | None = None,
         payload_length: int | None = None) -> bytes:
    """The state of ``entries`` ((tag, value) pairs) with its checksum; lengths as given or true."""
    payload = b"".join(bytes([tag]) + struct.pack("<Q", value & (2**64 - 1))
                       for tag, value in entries)
    head = MAGIC + struct.pack("<QQ", FORMAT, len(guid) if guid_length is None else guid_length) \
        + guid + struct.pack("<Q", len(payload) if payload_length is None else payload_length)
    body = head + payload
    return body + struct.pack("<Q", fnv1a(body))


def real_bits(x: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def bits_real(bits: int) -> float:
    return struct.unpack("<d", struct.pack("<Q", bits & (2**64 - 1)))[0]


def candidates(entries, k: int) -> list[int]:
    """Values (as bits) worth trying for item ``k``: edges of its type and its neighbours."""
    tag, bits = entries[k]
    if tag == ord("R"):
        old = bits_real(bits)
        others = sorted({bits_real(b) for t, b in entries if t == ord("R")} - {old})[:6]
        finite = math.isfinite(old)
        reals = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 5e-324, -1.0,
                 *([old + 1.0, old - 1.0, old * 2.0 + 1.0, math.nextafter(old, math.inf),
                    math.nextafter(old, -math.inf)] if finite else []),
                 *others, *(math.nextafter(o, math.inf) for o in others)]
        return [real_bits(x) for x in reals]
    if tag == ord("I"):
        old = struct.unpack("<q", struct.pack("<Q", bits))[0]
        return [v & (2**64 - 1) for v in (-1, 0, 1, old + 1, old - 1, 2**62 - 1, 2**62,
                                           2**63 - 1, -2**63, 10000, 10001, 2**31)]
    return [0, 1, 2, 255, 2**63]


def mutate(data: bytes, corr) -> bytes:
    """``data`` with the corruption ``corr`` (a list, as JSON keeps it) and a valid checksum.

    ``["item", k, bits]`` item k gets the value bits; ``["tag", k, tag]`` its tag byte;
    ``["count", k, delta]`` the Integer item k (a count) changes by delta, and as many
    entries of two items as delta are repeated after it (or its last entries dropped);
    ``["drop", k]`` / ``["dup", k]`` item k removed / repeated; ``["length", field,
    delta]`` field 0 (guid length) or 1 (payload length) off by delta.

    Raises
    ------
    ValueError
        If ``corr`` does not apply to ``data``.
    """
    guid, entries = items(data)
    kind = corr[0]
    if kind == "length":
        lengths = [None, None]
        lengths[corr[1]] = (len(guid), len(data) - 8 - 32 - len(guid))[corr[1]] + corr[2]
        return pack(guid, entries, *lengths)
    k = corr[1]
    if not 0 <= k < len(entries):
        raise ValueError("corruption outside the items")
    tag, bits = entries[k]
    if kind == "item":
        entries[k] = (tag, corr[2])
    elif kind == "tag":
        entries[k] = (corr[2], bits)
    elif kind == "drop":
        del entries[k]
    elif kind == "dup":
        entries.insert(k, entries[k])
    elif kind == "count":
        if tag != ord("I") or not 0 <= bits <= 10000:
            raise ValueError("not a count")
        delta, n = corr[2], bits
        group = entries[k + 1:k + 1 + 2 * n]
        if len(group) != 2 * n or n + delta < 0:
            raise ValueError("not a count of pairs")
        if delta > 0:   # the last entry (or the two items before the count) again
            extra = (group[-2:] if n else entries[max(0, k - 2):k]) * delta
            entries[k + 1 + 2 * n:k + 1 + 2 * n] = extra
        else:
            del entries[k + 1 + 2 * (n + delta):k + 1 + 2 * n]
        entries[k] = (tag, n + delta)
    else:
        raise ValueError(f"unknown corruption {kind}")
    return pack(guid, entries)


#: values of item 0 (the FMI state, 0 to 3) that :func:`random_corruption` tries
BAD_FMI_STATES = [-1 & (2**64 - 1), 4, 2**63]


def random_corruption(rng, data: bytes, pick) -> list:
    """A structure-aware corruption of ``data`` drawn with ``rng`` (numpy Generator).

    Item 0, the FMI state, only gets values outside 0 to 3 (and is never taken
    for a count): the fuzzer's validity model follows the FMI state, not the
    states a corruption could turn it into.
    """
    _, entries = items(data)
    kind = pick(rng, ["item", "item", "item", "tag", "count", "drop", "dup", "length"])
    if kind == "length":
        return [kind, int(rng.integers(2)), pick(rng, [-9, -1, 1, 9, 2**40])]
    if kind == "count":
        counts = [k for k, (t, b) in enumerate(entries) if t == ord("I") and b <= 100 and k]
        if not counts:
            kind = "item"
        else:
            return [kind, pick(rng, counts), pick(rng, [-1, 1, 2])]
    k = int(rng.integers(len(entries)))
    if kind == "item":
        return [kind, k, pick(rng, BAD_FMI_STATES if k == 0 else candidates(entries, k))]
    if kind == "tag":
        return [kind, k, pick(rng, [t for t in (*TAGS, 0, ord("X")) if t != entries[k][0]])]
    return [kind, k]

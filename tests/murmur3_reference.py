#!/usr/bin/env python3
"""An independent MurmurHash3_x86_32 (Austin Appleby's public-domain algorithm,
written from its description, not from OpenEXR's code) for the object-id tests.

Run without arguments it checks itself against published test vectors and then
against the table REFERENCE, which the C++ tests (tests/object_ids_test.cpp)
hold as their expected ids; any disagreement fails. With names as arguments it
prints "NAME<TAB>HASH" for each (how the table was made)."""
import sys


def murmur3_32(data: bytes, seed: int = 0) -> int:
    c1, c2, mask = 0xCC9E2D51, 0x1B873593, 0xFFFFFFFF
    h = seed & mask
    rotl = lambda x, r: ((x << r) | (x >> (32 - r))) & mask
    n = len(data) // 4
    for i in range(n):
        k = int.from_bytes(data[4 * i:4 * i + 4], "little")
        k = rotl((k * c1) & mask, 15) * c2 & mask
        h = (rotl(h ^ k, 13) * 5 + 0xE6546B64) & mask
    tail = data[4 * n:]
    if tail:
        k = int.from_bytes(tail, "little")
        k = rotl((k * c1) & mask, 15) * c2 & mask
        h ^= k
    h ^= len(data)
    h ^= h >> 16
    h = (h * 0x85EBCA6B) & mask
    h ^= h >> 13
    h = (h * 0xC2B2AE35) & mask
    h ^= h >> 16
    return h


# Published vectors for MurmurHash3_x86_32 (SMHasher's reference implementation,
# as listed with the algorithm on Wikipedia and in Stack Overflow question 14747343).
PUBLISHED = [
    (b"", 0, 0x00000000),
    (b"", 1, 0x514E28B7),
    (b"", 0xFFFFFFFF, 0x81F16F39),
    (b"\x00\x00\x00\x00", 0, 0x2362F9DE),
    (b"aaaa", 0x9747B28C, 0x5A97808A),
    (b"abc", 0, 0xB3DD93FA),
    (b"Hello, world!", 0x9747B28C, 0x24884CBA),
    (b"The quick brown fox jumps over the lazy dog", 0x9747B28C, 0x2FA826CD),
]

# Object names the C++ tests render or merge, and their ids (seed 0).
REFERENCE = {
    "": 0,
    "ball": 1683831748,
    "ground": 3316981470,
    "tree": 696559717,
    "nearLeft": 3194692582,
    "farRight": 3439175901,
    "node0": 2405097624,
    "twin": 3444800112,
    "group/node5": 733153473,
    "group/twin#4": 2244033424,
    "group/twin#7": 3206852463,
}


def main() -> int:
    if len(sys.argv) > 1:
        for name in sys.argv[1:]:
            print(f"{name}\t{murmur3_32(name.encode())}")
        return 0
    bad = 0
    for data, seed, want in PUBLISHED:
        got = murmur3_32(data, seed)
        if got != want:
            print(f"published vector {data!r} seed {seed:#x}: got {got:#010x}, want {want:#010x}")
            bad += 1
    for name, want in REFERENCE.items():
        got = murmur3_32(name.encode())
        if got != want:
            print(f"REFERENCE {name!r}: table says {want}, the hash is {got}")
            bad += 1
    print(f"{len(PUBLISHED)} published vectors, {len(REFERENCE)} reference names: {bad} wrong")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

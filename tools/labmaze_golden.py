#!/usr/bin/env python3
"""Writes reference mazes from the real labmaze 1.0.6 wheel for crates/maze's golden test.

Run from the repository root with the project venv:
    .venv/bin/python tools/labmaze_golden.py
Output: crates/maze/tests/golden/labmaze_1.0.6.jsonl, one maze per line:
{"params": {<every RandomMaze argument>, "random_seed_u64": <seed as the u64 mt19937_64 sees>},
 "entity": <entity_layer string>, "variations": <variations_layer string>}.
labmaze's `random_seed` is a C++ int, so large 64-bit engine seeds are reached through
negative ints (two's complement: -1 -> 2**64 - 1).
"""
import json
import os
import random

import labmaze

OUT = os.path.join(os.path.dirname(__file__), "..", "crates", "maze", "tests", "golden",
                   "labmaze_1.0.6.jsonl")
SIZES = [7, 9, 11, 13, 15, 17, 19, 21]
# DeepMind Lab explore_object_locations: small / large parameter sets (ENV_SPEC section 1).
SMALL = dict(max_rooms=4, room_min_size=3, room_max_size=5)
LARGE = dict(max_rooms=9, room_min_size=3, room_max_size=3)
DMLAB_TOKENS = dict(spawns_per_room=5, spawn_token="P", objects_per_room=4, object_token="A")
DEFAULTS = dict(height=11, width=11, max_rooms=4, room_min_size=3, room_max_size=5,
                retry_count=1000, extra_connection_probability=0.0, max_variations=26,
                has_doors=False, simplify=True, spawns_per_room=0, spawn_token="P",
                objects_per_room=0, object_token="G")

rand = random.Random(20240601)


def seeds(k):
    """k seeds: small ones, large positive ints and negative ints (large u64 seeds)."""
    out = []
    for i in range(k):
        kind = i % 3
        if kind == 0:
            out.append(rand.randrange(0, 1000))
        elif kind == 1:
            out.append(rand.randrange(2**30, 2**31))
        else:
            out.append(rand.randrange(-2**31, 0))
    return out


def cases():
    # Core: every size x both DMLab sets x variations 1 and 5, DMLab token counts.
    for size in SIZES:
        for pset in (SMALL, LARGE):
            for var in (1, 5):
                for s in seeds(11):
                    yield dict(height=size, width=size, max_variations=var, random_seed=s,
                               **pset, **DMLAB_TOKENS)
    # Doors, extra connections, unlimited rooms, no simplification.
    for size in SIZES:
        for pset in (SMALL, LARGE):
            for s in seeds(2):
                yield dict(height=size, width=size, has_doors=True, random_seed=s, **pset,
                           **DMLAB_TOKENS)
                yield dict(height=size, width=size, has_doors=True,
                           extra_connection_probability=0.3, random_seed=s, **pset)
                yield dict(height=size, width=size, extra_connection_probability=0.3,
                           max_variations=5, random_seed=s, **pset, **DMLAB_TOKENS)
            s = seeds(1)[0]
            yield dict(height=size, width=size, simplify=False, random_seed=s, **pset,
                       **DMLAB_TOKENS)
            yield dict(height=size, width=size, simplify=False, has_doors=True,
                       extra_connection_probability=0.3, random_seed=s + 1, **pset)
            p0 = dict(pset, max_rooms=0)
            for s in seeds(2):
                yield dict(height=size, width=size, random_seed=s, **p0, **DMLAB_TOKENS)
    # labmaze defaults (no tokens, 26 variations) and custom tokens.
    for s in seeds(24):
        yield dict(random_seed=s)
    tokens = [("S", "O"), ("@", "#"), ("x", "x"), ("1", "2"), ("~", "!")]
    for i, s in enumerate(seeds(25)):
        sp, ob = tokens[i % len(tokens)]
        size = SIZES[i % len(SIZES)]
        yield dict(height=size, width=size, spawns_per_room=3 + i % 4, spawn_token=sp,
                   objects_per_room=1 + i % 6, object_token=ob, max_variations=1 + i % 26,
                   random_seed=s, **(SMALL if i % 2 else LARGE))
    # Odd shapes and edge parameters labmaze accepts.
    for s in seeds(4):
        yield dict(height=7, width=21, random_seed=s, **DMLAB_TOKENS)
        yield dict(height=21, width=9, random_seed=s, **dict(LARGE, max_rooms=0))
        yield dict(height=13, width=13, room_min_size=4, room_max_size=6, random_seed=s)
        yield dict(height=11, width=11, room_min_size=1, room_max_size=1, max_rooms=0,
                   random_seed=s, spawns_per_room=1)
        yield dict(height=15, width=15, room_min_size=3, room_max_size=9, max_rooms=2,
                   random_seed=s, objects_per_room=50, object_token="A")
        yield dict(height=9, width=9, retry_count=3, max_rooms=0, random_seed=s)
        yield dict(height=11, width=11, retry_count=0, random_seed=s)
        yield dict(height=17, width=17, max_rooms=9, room_min_size=3, room_max_size=3,
                   extra_connection_probability=1.0, has_doors=True, random_seed=s)
    for s in (0, 1, -1, 2**31 - 1, -2**31):
        yield dict(height=11, width=11, random_seed=s, **SMALL, **DMLAB_TOKENS)
    yield dict(random_seed=1)  # RandomMaze(random_seed=1): every default


def main():
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    n = 0
    with open(OUT, "w") as f:
        for case in cases():
            params = dict(DEFAULTS, **case)
            m = labmaze.RandomMaze(**params)
            params["random_seed_u64"] = params["random_seed"] % 2**64
            # The native strings, exactly as labmaze's C++ generator returns them.
            rec = dict(params=params, entity=m._native_maze.entity_layer,
                       variations=m._native_maze.variations_layer)
            assert rec["entity"] == str(m.entity_layer)
            f.write(json.dumps(rec, sort_keys=True) + "\n")
            n += 1
    print(f"wrote {n} mazes to {os.path.normpath(OUT)} ({os.path.getsize(OUT)} bytes)")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Compare two force dumps of `force_bench --dump` (issue 9: GPU forces against CPU forces).

    python3 perf/compare_dump.py REFERENCE.txt OTHER.txt [--tol 1e-12]

Checks, in this order, and prints one line each:
  1. the same configuration: identical ids and bitwise identical state (position, radius,
     velocity, angular velocity), so that the two runs computed the same problem;
  2. the same neighbor pair set (unordered pairs by global id);
  3. forces: max_i |F_a,i - F_b,i| / max_i |F_a,i| <= tol, and the same for torques (relative to
     the largest torque), fp64 round-off being ~1e-16 per operation.
Exit status 0 when all pass, 1 when one fails, 2 on unreadable input. numpy only.
"""
import argparse
import io
import sys

import numpy as np

STATE = slice(1, 11)      # x y z radius vx vy vz wx wy wz
FORCE = slice(11, 14)
TORQUE = slice(14, 17)


def read(path):
    header, particles, pairs, section = {}, [], [], None
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                words = line[1:].split()
                if words and words[0] == "particles":
                    section = particles
                elif words and words[0] == "pairs":
                    section = pairs
                elif words:
                    header[words[0]] = " ".join(words[1:])
                continue
            if section is None:
                raise ValueError(f"{path}: data before a '# particles' line")
            section.append(line)
    if "polydem" not in header:
        raise ValueError(f"{path}: not a polydem force dump")
    p = np.loadtxt(io.StringIO("".join(particles)), dtype=np.float64, ndmin=2)
    ids = np.loadtxt(io.StringIO("".join(particles)), dtype=np.int64, usecols=0, ndmin=1)
    q = np.loadtxt(io.StringIO("".join(pairs)), dtype=np.int64, ndmin=2) if pairs else np.zeros((0, 2), np.int64)
    if p.shape[1] != 17 or (q.size and q.shape[1] != 2):
        raise ValueError(f"{path}: expected 17 particle columns and 2 pair columns")
    order = np.argsort(ids, kind="stable")
    q = np.sort(q, axis=1)
    q = q[np.lexsort((q[:, 1], q[:, 0]))] if q.size else q
    return header, ids[order], p[order], q


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reference")
    ap.add_argument("other")
    ap.add_argument("--tol", type=float, default=1e-12, help="relative force/torque tolerance (default 1e-12)")
    args = ap.parse_args()
    try:
        ha, ida, a, pa = read(args.reference)
        hb, idb, b, pb = read(args.other)
    except (OSError, ValueError) as e:
        print(f"compare_dump: {e}")
        return 2
    print(f"reference: {args.reference}: {ha.get('backend', '?')}; {ha.get('n', '?')}")
    print(f"other:     {args.other}: {hb.get('backend', '?')}; {hb.get('n', '?')}")
    ok = True

    same_ids = ida.shape == idb.shape and np.array_equal(ida, idb)
    same_state = same_ids and np.array_equal(a[:, STATE], b[:, STATE])
    if same_state:
        print(f"PASS configuration: {len(ida)} particles, ids and state bitwise identical")
    else:
        ok = False
        if not same_ids:
            print(f"FAIL configuration: particle ids differ ({len(ida)} vs {len(idb)} particles)")
        else:
            d = np.abs(a[:, STATE] - b[:, STATE]).max()
            print(f"FAIL configuration: state differs (max |difference| {d:.3e}): not the same problem")

    set_a = {tuple(r) for r in pa.tolist()}
    set_b = {tuple(r) for r in pb.tolist()}
    only_a, only_b = len(set_a - set_b), len(set_b - set_a)
    if only_a == 0 and only_b == 0 and len(pa) == len(pb):
        print(f"PASS pair set: {len(pa)} pairs identical")
    else:
        ok = False
        dup = (len(pa) - len(set_a)) + (len(pb) - len(set_b))
        print(f"FAIL pair set: {len(pa)} vs {len(pb)} pairs; {only_a} only in the reference, {only_b} only in the "
              f"other, {dup} duplicates")

    if same_ids:
        for name, cols in (("forces", FORCE), ("torques", TORQUE)):
            fa, fb = a[:, cols], b[:, cols]
            scale = np.sqrt((fa * fa).sum(axis=1)).max()
            diff = np.sqrt(((fa - fb) ** 2).sum(axis=1))
            worst = int(diff.argmax())
            rel = diff.max() / scale if scale > 0 else (0.0 if diff.max() == 0 else np.inf)
            bitwise = np.array_equal(fa, fb)
            verdict = "PASS" if rel <= args.tol else "FAIL"
            ok = ok and rel <= args.tol
            print(f"{verdict} {name}: max |difference| / max |value| = {rel:.3e} (tolerance {args.tol:g}; largest "
                  f"|value| {scale:.6e}, worst particle id {ida[worst]}){'; bitwise identical' if bitwise else ''}")
    for key in ("contacts",):
        if ha.get(key) != hb.get(key):
            print(f"note: header '{key}' differs: {ha.get(key)} / {hb.get(key)}")
    print("RESULT: PASS" if ok else "RESULT: FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

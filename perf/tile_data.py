#!/usr/bin/env python3
"""Replicate a periodic packing (a LAMMPS data file as polydem writes it: atom_style sphere,
"Atoms # sphere" rows id type diameter density x y z [ix iy iz], optional Velocities rows
id vx vy vz wx wy wz) nx x ny x nz times into a larger periodic box.

    python3 perf/tile_data.py IN.data OUT.data NX NY NZ [--shuffle SEED]

A periodic packing tiled by its own period is the same packing (every contact, overlap and force
repeats exactly), so an equilibrated sample of N particles gives one of N * NX * NY * NZ at the
same solid fraction and stress: how perf/step_bench.sh gets dense packings of 1e5 particles from
compressions of a few thousand. Ids of copy k are id + k * max_id.

--shuffle SEED writes the Atoms rows in a random order (Python's random.Random(SEED)): the
spatially unordered input that a file written by another code (LAMMPS writes atoms in its own
order) gives; the packing itself is the same."""
import random
import sys


def read(path):
    lines = open(path).read().splitlines()
    box, atoms, velocities, section = {}, [], {}, None
    for line in lines[1:]:
        text = line.split("#")[0].strip()
        if not text:
            continue
        words = text.split()
        if len(words) == 4 and words[2].endswith("lo") and words[3].endswith("hi"):
            box[words[2][0]] = (float(words[0]), float(words[1]))
        elif words[0] in ("Atoms", "Velocities"):
            section = words[0]
        elif section == "Atoms":
            atoms.append(words)
        elif section == "Velocities":
            velocities[int(words[0])] = words[1:]
    if set(box) != {"x", "y", "z"} or not atoms:
        sys.exit(f"tile_data.py: {path}: no box or no Atoms section")
    return box, atoms, velocities


def main():
    args = sys.argv[1:]
    seed = None
    if len(args) == 7 and args[5] == "--shuffle":
        seed = int(args[6])
        args = args[:5]
    if len(args) != 5:
        sys.exit(__doc__)
    source, target = args[0], args[1]
    counts = [int(v) for v in args[2:5]]
    if min(counts) < 1:
        sys.exit("tile_data.py: NX NY NZ must be >= 1")
    box, atoms, velocities = read(source)
    lo = [box[a][0] for a in "xyz"]
    length = [box[a][1] - box[a][0] for a in "xyz"]
    max_id = max(int(a[0]) for a in atoms)
    total = len(atoms) * counts[0] * counts[1] * counts[2]
    with open(target, "w") as out:
        out.write(f"tiled {counts[0]}x{counts[1]}x{counts[2]} from {source}\n\n{total} atoms\n1 atom types\n\n")
        for d, a in enumerate("xyz"):
            out.write(f"{lo[d]!r} {lo[d] + counts[d] * length[d]!r} {a}lo {a}hi\n")
        out.write("\nAtoms # sphere\n\n")
        copies = [(i, j, k) for i in range(counts[0]) for j in range(counts[1]) for k in range(counts[2])]
        rows = []
        for c, shift in enumerate(copies):
            for a in atoms:
                x = [float(a[4 + d]) + shift[d] * length[d] for d in range(3)]
                rows.append(f"{int(a[0]) + c * max_id} 1 {a[2]} {a[3]} {x[0]!r} {x[1]!r} {x[2]!r} 0 0 0\n")
        if seed is not None:
            random.Random(seed).shuffle(rows)
        out.writelines(rows)
        if velocities:
            out.write("\nVelocities\n\n")
            for c, _ in enumerate(copies):
                for a in atoms:
                    v = velocities.get(int(a[0]), ["0"] * 6)
                    out.write(f"{int(a[0]) + c * max_id} {' '.join(v)}\n")
    print(f"{target}: {total} particles, box {[counts[d] * length[d] for d in range(3)]}"
          + (f", rows shuffled (seed {seed})" if seed is not None else ""))


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Coordination numbers of a polydem checkpoint under several rattler rules (issue 20, item 1).

    /usr/bin/python3 scripts/coordination.py CHECKPOINT.h5 [...] [--csv]

Contacts are found again from the checkpoint's positions and radii (periodic orthogonal box): a
pair touches when r_i + r_j - |x_ij| > 0, as in polydem's force law. Needs Debian's python3-numpy,
python3-scipy and python3-h5py. For each file it prints:

  N, C              particles and contacts
  Z                 2C / N, all particles (Table 1's Z0)
  Z_mech            (2C - N1) / (N - N0 - N1): one pass, particles with 0 or 1 contact taken out
                    (Thornton's definition; polydem's z_mech column, the check of this script)
  Z_mech,iter2      particles with fewer than 2 contacts removed with their contacts, repeated
                    until every particle left has 2 or more; 2C' / N'
  Z_mech,iter4      the same with fewer than 4 (the frictional stability minimum of the paper's
                    f_NR); 2C' / N'
  Z_4               the mean contact count of the particles with at least 4 contacts (one pass;
                    "stress-transmitting" read as the paper's f_NR criterion)
  f_NR              fraction with at least 4 contacts (the paper's non-rattler fraction)
  f_iter2, f_iter4  fraction of particles left by the two iterative rules
"""
import sys

import h5py
import numpy as np
from scipy.spatial import cKDTree


def contacts(path):
    """Particle count and the touching pairs (i, j) of a checkpoint."""
    r, pairs, _ = contacts_with_overlap(path)
    return len(r), pairs


def contacts_with_overlap(path):
    """Radii, the touching pairs (i, j) and their overlaps r_i + r_j - |x_ij| > 0."""
    with h5py.File(path, "r") as f:
        lo = np.asarray(f.attrs["box_lo"], dtype=float)
        length = np.asarray(f.attrs["box_length"], dtype=float)
        x = np.asarray(f["particles/position"], dtype=float).reshape(-1, 3)
        r = np.asarray(f["particles/radius"], dtype=float).reshape(-1)
    x = np.mod(x - lo, length)
    x[x >= length] = 0.0  # mod can round up to the period itself
    tree = cKDTree(x, boxsize=length)
    pairs = tree.query_pairs(2.0 * r.max(), output_type="ndarray")
    d = x[pairs[:, 0]] - x[pairs[:, 1]]
    d -= length * np.round(d / length)
    gap = np.sqrt((d * d).sum(axis=1)) - r[pairs[:, 0]] - r[pairs[:, 1]]
    touching = gap < 0.0
    return r, pairs[touching], -gap[touching]


def iterative(n, pairs, minimum):
    """Remove particles with fewer than `minimum` contacts, with their contacts, until none is left."""
    alive_pair = np.ones(len(pairs), dtype=bool)
    alive = np.ones(n, dtype=bool)
    while True:
        count = np.bincount(pairs[alive_pair].ravel(), minlength=n)
        drop = alive & (count < minimum)
        if not drop.any():
            return alive.sum(), alive_pair.sum()
        alive &= ~drop
        alive_pair &= alive[pairs[:, 0]] & alive[pairs[:, 1]]


def measures(path):
    n, pairs = contacts(path)
    c = len(pairs)
    count = np.bincount(pairs.ravel(), minlength=n)
    n0, n1 = (count == 0).sum(), (count == 1).sum()
    out = {"N": n, "C": c, "Z": 2.0 * c / n,
           "Z_mech": (2.0 * c - n1) / (n - n0 - n1), "f_NR": (count >= 4).sum() / n,
           "Z_4": count[count >= 4].mean() if (count >= 4).any() else 0.0}
    for m in (2, 4):
        left, c_left = iterative(n, pairs, m)
        out[f"Z_mech_iter{m}"] = 2.0 * c_left / left if left else 0.0
        out[f"f_iter{m}"] = left / n
    return out


def main(argv):
    csv = "--csv" in argv
    files = [a for a in argv if a != "--csv"]
    if not files:
        sys.exit(__doc__)
    keys = ["N", "C", "Z", "Z_mech", "Z_mech_iter2", "Z_mech_iter4", "Z_4", "f_NR", "f_iter2", "f_iter4"]
    if csv:
        print("file," + ",".join(keys))
    for path in files:
        m = measures(path)
        if csv:
            print(path + "," + ",".join(f"{m[k]:.6g}" for k in keys))
        else:
            print(path + ": " + ", ".join(f"{k} = {m[k]:.4f}" if isinstance(m[k], float) else f"{k} = {m[k]}"
                                          for k in keys))


if __name__ == "__main__":
    main(sys.argv[1:])

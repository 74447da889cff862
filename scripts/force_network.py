#!/usr/bin/python3
"""Normal contact force statistics of polydem checkpoints (the paper's Figure 12: the force
network's inhomogeneity against the inertial number; issue 20, item 3).

    /usr/bin/python3 scripts/force_network.py CHECKPOINT.h5 [...]

Contacts are found again from the checkpoint's positions and radii (scripts/coordination.py) and
each carries its elastic Hertz normal force N = (4/3) E* sqrt(R*) delta^(3/2), R* = r_i r_j /
(r_i + r_j), delta = r_i + r_j - |x_ij| (polydem's law without its damping part). Everything below
is of N / <N>, in which E* cancels. For each file it prints:

  C            contacts
  cv           standard deviation of N / <N> (0: every contact carries the mean force)
  strong       fraction of contacts with N > <N> (the strong network of Radjai et al.)
  strong_share share of the sum of N carried by those contacts
  p99, max     99th percentile and largest N / <N>
"""
import sys

import numpy as np

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from coordination import contacts_with_overlap  # noqa: E402


def measures(path):
    r, pairs, overlap = contacts_with_overlap(path)
    ri, rj = r[pairs[:, 0]], r[pairs[:, 1]]
    force = np.sqrt(ri * rj / (ri + rj)) * overlap ** 1.5
    x = force / force.mean()
    strong = x > 1.0
    return {"C": len(x), "cv": float(x.std()), "strong": float(strong.mean()),
            "strong_share": float(x[strong].sum() / x.sum()), "p99": float(np.percentile(x, 99)),
            "max": float(x.max())}


def main(argv):
    if not argv:
        sys.exit(__doc__)
    for path in argv:
        m = measures(path)
        print(path + ": " + ", ".join(f"{k} = {v}" if k == "C" else f"{k} = {v:.4f}" for k, v in m.items()))


if __name__ == "__main__":
    main(sys.argv[1:])

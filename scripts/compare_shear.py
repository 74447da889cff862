#!/usr/bin/python3
"""The paper's Figures 6-8 for several runs on one plot: eta = q/p, eps_v and Z_mech against eps_1
of each run's shear stage (the last stage in its thermo.csv).

    /usr/bin/python3 scripts/compare_shear.py OUT.png LABEL=RUN_DIR/thermo.csv [...]
"""
import csv
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for item in argv[1:]:
        label, path = item.split("=", 1)
        rows = list(csv.DictReader(open(path)))
        last = rows[-1]["stage"]
        rows = [r for r in rows if r["stage"] == last]
        e1 = [100 * float(r["eps_1"]) for r in rows]
        for ax, key, scale in zip(axes, ("eta", "eps_v", "z_mech"), (1, 100, 1)):
            ax.plot(e1, [scale * float(r[key]) for r in rows], label=label)
    for ax, name in zip(axes, ("η = q/p (Fig. 6)", "ε_v (%) (Fig. 7), compression > 0", "Z_mech (Fig. 8)")):
        ax.set_xlabel("ε_1 (%)")
        ax.set_title(name)
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(argv[0], dpi=110)
    print(argv[0])


if __name__ == "__main__":
    main(sys.argv[1:])

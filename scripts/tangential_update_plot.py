#!/usr/bin/env python3
"""eta and Z_mech against the axial strain for both tangential updates and the control
(scripts/tangential_update_study.sh's runs): OUTROOT/plots -> results/tangential_update/*.png.

Usage: scripts/tangential_update_plot.py OUTROOT OUTDIR
"""
import csv
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def shear(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    last = max(float(r["stage"]) for r in rows)
    return [r for r in rows if float(r["stage"]) == last]


def main():
    root, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    cases = [("A5", "1e-3"), ("A5", "1e-4"), ("A10", "1e-3"), ("A10", "1e-4")]
    styles = {"time_consistent": ("time-consistent", "C0", "-"), "lammps2021": ("LAMMPS 2021", "C3", "-"),
              "perturbed": ("time-consistent, e + 1e-12 (control)", "C0", ":")}
    for key, label in (("eta", "η = q/p"), ("z_mech", "Z_mech")):
        fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharey=True)
        for ax, (sample, inertia) in zip(axes.flat, cases):
            for update, (name, colour, line) in styles.items():
                p = os.path.join(root, sample, update, "I_" + inertia, "thermo.csv")
                if not os.path.exists(p):
                    continue
                rows = shear(p)
                ax.plot([100 * float(r["eps_1"]) for r in rows], [float(r[key]) for r in rows], line, color=colour,
                        label=name, lw=1)
            ax.set_title(f"{sample}, I_dmax = {inertia}")
            ax.set_xlabel("ε1 (%)")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes.flat[0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(out, f"{key}_vs_strain.png"), dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())

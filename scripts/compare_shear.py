#!/usr/bin/python3
"""The paper's Figures 6-8 for several runs on one plot: eta = q/p, eps_v and Z_mech against eps_1
of each run's shear stage (the last stage in its thermo.csv).

    /usr/bin/python3 scripts/compare_shear.py OUT.png LABEL=RUN_DIR/thermo.csv [...]

Also prints a markdown table, one row per run: eta at eps_1 = 1 % and 2 % (interpolated), eps_v
and Z_mech at 2 %, and the means of eta and Z_mech over eps_1 in [1.5 %, 2 %] (a run that stops
short of a strain by more than 2 % of it gets "-"; one within that reads its last row).
"""
import csv
import sys

import numpy as np

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    table = ["| run | η at 1 % | η at 2 % | ε_v at 2 % (%, compression > 0) | Z_mech at 2 % | η, mean over [1.5, 2] % | Z_mech, mean over [1.5, 2] % |",
             "|---|---|---|---|---|---|---|"]
    for k, item in enumerate(argv[1:]):
        label, path = item.split("=", 1)
        # The ten default colours, then the same with dashes: more than ten runs stay apart.
        style = {"color": f"C{k % 10}", "ls": ("-", "--", ":")[k // 10 % 3]}
        rows = [r for r in csv.DictReader(open(path)) if r.get("eps_1") not in (None, "")]
        last = rows[-1]["stage"]
        rows = [r for r in rows if r["stage"] == last]
        eps = np.array([float(r["eps_1"]) for r in rows])

        def at(key, strain, scale=1.0, rows=rows, eps=eps):
            if eps.size == 0 or eps.max() < strain * (1 - 2e-2):  # the last row may stop just short
                return "-"
            return f"{scale * np.interp(strain, eps, [float(r[key]) for r in rows]):.3f}"

        def mean(key, rows=rows, eps=eps):
            window = (eps >= 0.015) & (eps <= 0.02 * (1 + 1e-9))
            if eps.size == 0 or eps.max() < 0.02 * (1 - 2e-2) or not window.any():
                return "-"
            return f"{np.mean([float(r[key]) for r, w in zip(rows, window) if w]):.3f}"

        table.append(f"| {label} | {at('eta', 0.01)} | {at('eta', 0.02)} | {at('eps_v', 0.02, 100)} | "
                     f"{at('z_mech', 0.02)} | {mean('eta')} | {mean('z_mech')} |")
        e1 = [100 * float(r["eps_1"]) for r in rows]
        for ax, key, scale in zip(axes, ("eta", "eps_v", "z_mech"), (1, 100, 1)):
            ax.plot(e1, [scale * float(r[key]) for r in rows], label=label, **style)
    for ax, name in zip(axes, ("η = q/p (Fig. 6)", "ε_v (%) (Fig. 7), compression > 0", "Z_mech (Fig. 8)")):
        ax.set_xlabel("ε_1 (%)")
        ax.set_title(name)
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(argv[0], dpi=110)
    print(argv[0])
    print("\n".join(table))


if __name__ == "__main__":
    main(sys.argv[1:])

#!/usr/bin/env python3
"""The table of results/tangential_update.md from scripts/tangential_update_study.sh's runs.

Usage: scripts/tangential_update_table.py OUTROOT [--strains 0.002,0.005,0.01] [--window 0.25]

For every sample, inertial number and axial strain e of --strains that a run reached: the means of
eta = q/p, phi, Z_mech and f_NR over the shear-stage rows with eps_1 in [(1 - window) e, e], for the
time-consistent and the LAMMPS-2021 tangential updates side by side, with their difference, and
the shear steps it took to reach e (the steps grow as 1/I: the lower I, the longer a spurious
accumulation has to act). Prints markdown; also a cost table from OUTROOT/walltimes.csv.
"""
import argparse
import csv
import os
import sys

UPDATES = ("time_consistent", "lammps2021")
# A control, where run: the time-consistent shear again with e perturbed at 1e-12 (round-off), whose
# difference from the time-consistent run is the spread of two runs of one law at this N.
CONTROL = "perturbed"
COLUMNS = (("eta", "η"), ("solid_fraction", "φ"), ("z_mech", "Z_mech"), ("f_nr", "f_NR"))


def shear_rows(path):
    """The rows of the shear (last) stage, as floats, with eps_1 measured from its first row."""
    with open(path) as f:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    last = max(r["stage"] for r in rows)
    rows = [r for r in rows if r["stage"] == last]
    return rows


def window_mean(rows, key, strain, window):
    sel = [r[key] for r in rows if (1.0 - window) * strain <= r["eps_1"] <= strain * (1 + 1e-9)]
    return sum(sel) / len(sel) if sel else None, len(sel)


def steps_to(rows, strain):
    first = rows[0]["step"]
    for r in rows:
        if r["eps_1"] >= strain * (1 - 1e-2):
            return int(r["step"] - first)
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("root")
    ap.add_argument("--strains", default="0.002,0.005,0.01")
    ap.add_argument("--window", type=float, default=0.25)
    a = ap.parse_args()
    strains = [float(s) for s in a.strains.split(",")]
    samples = sorted(d for d in os.listdir(a.root) if os.path.isdir(os.path.join(a.root, d)))
    print("| sample | I_dmax | ε1 | shear steps | " +
          " | ".join(f"{label} tc | {label} 2021 | Δ{label} (control)" for _, label in COLUMNS) + " |")
    print("|---|---|---|---|" + "---|---|---|" * len(COLUMNS))
    for sample in samples:
        inertia = set()
        for u in UPDATES:
            d = os.path.join(a.root, sample, u)
            if os.path.isdir(d):
                inertia |= {x[2:] for x in os.listdir(d) if x.startswith("I_")}
        for I in sorted(inertia, key=lambda s: -float(s)):
            runs = {}
            for u in UPDATES:
                p = os.path.join(a.root, sample, u, "I_" + I, "thermo.csv")
                if os.path.exists(p):
                    runs[u] = shear_rows(p)
            if len(runs) < 2:
                continue
            p = os.path.join(a.root, sample, CONTROL, "I_" + I, "thermo.csv")
            control = shear_rows(p) if os.path.exists(p) else None
            for e in strains:
                reached = all(max(r["eps_1"] for r in rows) >= e * (1 - 1e-2) for rows in runs.values())
                if not reached:
                    continue
                cells = []
                for key, _ in COLUMNS:
                    tc, _ = window_mean(runs["time_consistent"], key, e, a.window)
                    old, _ = window_mean(runs["lammps2021"], key, e, a.window)
                    if tc is None or old is None:
                        cells += ["–", "–", "–"]
                        continue
                    fmt = "{:.4f}" if key != "z_mech" else "{:.3f}"
                    spread = ""
                    if control and max(r["eps_1"] for r in control) >= e * (1 - 1e-2):
                        c, _ = window_mean(control, key, e, a.window)
                        spread = " ({:+.4f})".format(tc - c)
                    cells += [fmt.format(tc), fmt.format(old), "{:+.4f}".format(tc - old) + spread]
                steps = steps_to(runs["time_consistent"], e)
                print(f"| {sample} | {I} | {100 * e:g} % | {steps if steps is not None else '–'} | " +
                      " | ".join(cells) + " |")
    wall = os.path.join(a.root, "walltimes.csv")
    if os.path.exists(wall):
        print()
        print("| sample | update | I_dmax | last step | wall (s) | exit |")
        print("|---|---|---|---|---|---|")
        with open(wall) as f:
            for r in csv.DictReader(f):
                print(f"| {r['sample']} | {r['update']} | {r['inertial_number']} | {r['steps']} | "
                      f"{r['wall_s']} | {r['exit_status']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

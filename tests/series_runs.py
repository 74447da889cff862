#!/usr/bin/env python3
"""Synthetic triaxial runs for the series figures of scripts/plot.py (tests/check_series_plot.sh).

  series_runs.py make HEADER ROOT     ROOT/<sample>/I_<I>/thermo.csv for two samples x three I_dmax
  series_runs.py verify ROOT CSV REF [point]
                                      checks plot.py's series.csv against the model below; REF is
                                      the I_dmax of the reference run the table must normalise by;
                                      point: the table holds point values at eps_1 = 1 % (--window 0
                                      --strain 0.01: row 40, eta + ETA_WOBBLE, no error bars)

HEADER is a real thermo.csv header (tests/fixtures/thermo_header.csv).  Each run has a compression
stage and an equilibration stage with values that must not leak into the figures (eta = 5, phi =
0.3, I_dmax = 0.1, ...), then a shear stage (the last) to eps_1 = 2 % in which eta, phi, Z_mech and
f_NR relax exponentially (strain scale 0.1 %) to critical-state values that are linear in
log10(I_dmax).  One file ends in a partly written line, as a running job's would.
"""
import csv
import json
import math
import os
import sys

SAMPLES = {"A5": 0.02, "B20": 0.05}  # d(eta_cs)/d(log10 I) of each sample
INERTIAL = [1e-2, 1e-3, 1e-4]
FINAL_STRAIN = 0.02
ROWS = 81
# eta alternates by +-ETA_WOBBLE about the model in the shear: the windowed mean barely moves
# (by ETA_WOBBLE / 21 over its 21 rows), its standard deviation (series.csv's eta_sd) is it.
ETA_WOBBLE = 5e-4


def critical_state(sample, inertial):
    x = math.log10(inertial / 1e-3)
    s = SAMPLES[sample] / 0.02
    return {"eta": 0.60 + SAMPLES[sample] * x, "solid_fraction": 0.66 - 0.005 * s * x,
            "z_mech": 4.6 - 0.05 * s * x, "f_nr": 0.50 + 0.02 * s * x}


def run_dir(root, sample, inertial):
    return os.path.join(root, sample, f"I_{inertial:.0e}")


def make(header_path, root):
    with open(header_path) as f:
        header = f.readline().strip().split(",")
    for needed in ("step", "time", "stage", "eps_1", "eta", "solid_fraction", "z_mech", "f_nr",
                   "i_dmax", "i_d50", "i_dbar"):
        if needed not in header:
            sys.exit(f"series_runs.py: {header_path} has no column {needed}")
    for sample in SAMPLES:
        for inertial in INERTIAL:
            cs = critical_state(sample, inertial)
            rows = []
            step = 0
            # Compression (stage 1) and equilibration (stage 2): nothing here may reach the figures.
            for stage, n in ((1, 5), (2, 3)):
                for k in range(n):
                    step += 1000
                    rows.append({"step": step, "stage": stage, "eps_1": 0.01 * k, "eta": 5.0,
                                 "solid_fraction": 0.3, "z_mech": 1.0, "f_nr": 0.05, "i_dmax": 0.1,
                                 "i_d50": 0.05, "i_dbar": 0.06, "p": 5e4})
            initial = {"eta": 0.0, "solid_fraction": 0.64, "z_mech": 5.2, "f_nr": 0.6}
            for k in range(ROWS):
                step += 1000
                eps = FINAL_STRAIN * k / (ROWS - 1)
                relax = math.exp(-eps / 1e-3)
                row = {"step": step, "stage": 3, "eps_1": eps}
                for name, value in cs.items():
                    row[name] = value + (initial[name] - value) * relax
                row["eta"] += ETA_WOBBLE * (-1) ** k
                wobble = 1.0 + 1e-3 * math.sin(1.7 * k)  # the servo's p fluctuates about p'
                row["i_dmax"] = inertial * wobble
                row["i_d50"] = 0.455 * inertial * wobble
                row["i_dbar"] = 0.537 * inertial * wobble
                row["p"] = 1e5 / wobble ** 2
                rows.append(row)
            directory = run_dir(root, sample, inertial)
            os.makedirs(directory, exist_ok=True)
            with open(os.path.join(directory, "thermo.csv"), "w", newline="") as f:
                out = csv.writer(f)
                out.writerow(header)
                for row in rows:
                    p = row["p"]
                    full = dict.fromkeys(header, 0.0)
                    full.update({"time": row["step"] * 1e-8, "volume": 6.2e-8, "q": row["eta"] * p,
                                 "q_invariant": abs(row["eta"]) * p, "z": 0.7 * row["z_mech"],
                                 "contacts": round(350 * row["z_mech"]), "strain_rate_axial": 6.27})
                    full.update({k: v for k, v in row.items() if k in full})
                    out.writerow([full[name] for name in header])
                if sample == "B20" and inertial == INERTIAL[0]:
                    f.write(f"{step + 1000},1e-05,0.0")  # a partly written last line
    print(f"series_runs.py: {len(SAMPLES) * len(INERTIAL)} runs under {root}")


def verify(root, table, reference, point=False):
    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
    if len(rows) != len(SAMPLES) * len(INERTIAL):
        sys.exit(f"series_runs.py: FAIL: {table} has {len(rows)} rows")
    checked = 0
    for row in rows:
        sample = os.path.basename(os.path.dirname(os.path.normpath(row["run"])))
        if sample not in SAMPLES or row["series"] != sample:
            sys.exit(f"series_runs.py: FAIL: row {row}: series label {row['series']!r}, run {row['run']}")
        inertial = next(i for i in INERTIAL if os.path.normpath(row["run"]) ==
                        os.path.normpath(run_dir(root, sample, i)))
        ratios = {"i_dmax": 1.0, "i_d50": 0.455, "i_dbar": 0.537}
        for column, ratio in ratios.items():
            if not math.isclose(float(row[column]), ratio * inertial, rel_tol=1e-3):
                sys.exit(f"series_runs.py: FAIL: {row['run']}: {column} = {row[column]}, expected "
                         f"{ratio * inertial:g}")
        if (inertial == reference) != (row["reference"] == "1"):
            sys.exit(f"series_runs.py: FAIL: {row['run']}: reference = {row['reference']}")
        cs, ref = critical_state(sample, inertial), critical_state(sample, reference)
        if point:
            cs["eta"] += ETA_WOBBLE
            ref["eta"] += ETA_WOBBLE
        for column, name in (("eta", "eta"), ("solid_fraction", "phi"), ("z_mech", "z_mech"), ("f_nr", "f_nr")):
            value, normalised = float(row[name]), float(row[name + "_normalised"])
            if not math.isclose(value, cs[column], rel_tol=1e-4):
                sys.exit(f"series_runs.py: FAIL: {row['run']}: {name} = {value}, expected {cs[column]:.6g}")
            if not math.isclose(normalised, cs[column] / ref[column], rel_tol=1e-4):
                sys.exit(f"series_runs.py: FAIL: {row['run']}: {name}_normalised = {normalised}, expected "
                         f"{cs[column] / ref[column]:.6g}")
            checked += 1
        # Error bars: eta's spread over the window, and the normalised one in quadrature.
        if point:
            if not (math.isnan(float(row["eta_sd"])) and math.isnan(float(row["eta_normalised_sd"]))):
                sys.exit(f"series_runs.py: FAIL: {row['run']}: a point value with an error bar")
            continue
        sd, norm_sd = float(row["eta_sd"]), float(row["eta_normalised_sd"])
        if not math.isclose(sd, ETA_WOBBLE, rel_tol=0.01):
            sys.exit(f"series_runs.py: FAIL: {row['run']}: eta_sd = {sd}, expected {ETA_WOBBLE:g}")
        rel = (ETA_WOBBLE / cs["eta"]) ** 2 + (0.0 if inertial == reference else (ETA_WOBBLE / ref["eta"]) ** 2)
        expected = cs["eta"] / ref["eta"] * math.sqrt(rel)
        if not math.isclose(norm_sd, expected, rel_tol=0.02):
            sys.exit(f"series_runs.py: FAIL: {row['run']}: eta_normalised_sd = {norm_sd}, expected {expected:.6g}")
    print(f"series_runs.py: {table}: {checked} values and their normalisation by I_dmax = {reference:g} OK")


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "make":
        make(sys.argv[2], sys.argv[3])
    elif len(sys.argv) in (5, 6) and sys.argv[1] == "verify" and sys.argv[5:] in ([], ["point"]):
        verify(sys.argv[2], sys.argv[3], float(sys.argv[4]), sys.argv[5:] == ["point"])
    else:
        sys.exit(__doc__)

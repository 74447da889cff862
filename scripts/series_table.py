#!/usr/bin/python3
"""Markdown tables of a series.csv written by scripts/plot.py --series (the values behind the
paper's Figures 9-11 and 15): one row per run, grouped by series (sample).

    /usr/bin/python3 scripts/series_table.py SERIES_CSV
    /usr/bin/python3 scripts/series_table.py --seeds SERIES_CSV

Columns: I_dmax, I_d50, I_dbar (the three inertial-number definitions of the paper), then eta,
phi and Z_mech with their values normalised by the series' reference run (I_dmax nearest 1e-3),
each +- the error bar plot.py gives (1 sd over the window), and f_NR.

--seeds: the sample-to-sample scatter, the paper's error bars. Series labelled "NAME seed K"
(one per seed of one sample) are grouped by NAME; per NAME and I_dmax (to 2 significant
digits), the number of seeds and the mean +- the standard deviation over the seeds (n - 1) of
eta, of each normalised value and of f_NR.
"""
import csv
import re
import statistics
import sys


def fmt(value, sd, digits):
    try:
        v, s = float(value), float(sd)
    except ValueError:
        return value
    if s != s:  # nan: a point value
        return f"{v:.{digits}f}"
    return f"{v:.{digits}f} ± {s:.1g}"  # the bar to one significant digit


def main(path):
    rows = list(csv.DictReader(open(path)))
    print("| sample | I_dmax | I_d50 | I_dbar | η | η / η(1e-3) | φ | φ / φ(1e-3) | Z_mech | Z_mech / Z_mech(1e-3) | f_NR |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in sorted(rows, key=lambda r: (r["series"], -float(r["i_dmax"]))):
        print(f"| {r['series']} | {float(r['i_dmax']):.2e} | {float(r['i_d50']):.2e} | {float(r['i_dbar']):.2e} | "
              f"{fmt(r['eta'], r.get('eta_sd', 'nan'), 3)} | {fmt(r['eta_normalised'], r.get('eta_normalised_sd', 'nan'), 3)} | "
              f"{fmt(r['phi'], r.get('phi_sd', 'nan'), 4)} | {fmt(r['phi_normalised'], r.get('phi_normalised_sd', 'nan'), 4)} | "
              f"{fmt(r['z_mech'], r.get('z_mech_sd', 'nan'), 3)} | {fmt(r['z_mech_normalised'], r.get('z_mech_normalised_sd', 'nan'), 3)} | "
              f"{float(r['f_nr']):.3f} |")


def seeds(path):
    groups = {}
    for r in csv.DictReader(open(path)):
        m = re.fullmatch(r"(.*\S)\s+seed\s+(\d+)", r["series"])
        if not m:
            continue
        key = (m.group(1), float(f"{float(r['i_dmax']):.2g}"))
        groups.setdefault(key, []).append(r)
    columns = ["eta", "eta_normalised", "phi_normalised", "z_mech_normalised", "f_nr"]
    print("| sample | I_dmax | seeds | η | η / η(1e-3) | φ / φ(1e-3) | Z_mech / Z_mech(1e-3) | f_NR |")
    print("|---|---|---|---|---|---|---|---|")
    for (name, i_dmax), rows in sorted(groups.items(), key=lambda kv: (kv[0][0], -kv[0][1])):
        cells = []
        for c in columns:
            values = [float(r[c]) for r in rows]
            mean = statistics.fmean(values)
            sd = statistics.stdev(values) if len(values) > 1 else float("nan")
            digits = 4 if c == "phi_normalised" else 3
            cells.append(f"{mean:.{digits}f}" if sd != sd else f"{mean:.{digits}f} ± {sd:.1g}")
        print(f"| {name} | {i_dmax:.0e} | {len(rows)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--seeds":
        seeds(sys.argv[2])
    elif len(sys.argv) == 2:
        main(sys.argv[1])
    else:
        sys.exit(__doc__)

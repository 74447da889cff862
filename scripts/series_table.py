#!/usr/bin/python3
"""Markdown tables of a series.csv written by scripts/plot.py --series (the values behind the
paper's Figures 9-11 and 15): one row per run, grouped by series (sample).

    /usr/bin/python3 scripts/series_table.py SERIES_CSV

Columns: I_dmax, I_d50, I_dbar (the three inertial-number definitions of the paper), then eta,
phi and Z_mech with their values normalised by the series' reference run (I_dmax nearest 1e-3),
each +- the error bar plot.py gives (1 sd over the window), and f_NR.
"""
import csv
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


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])

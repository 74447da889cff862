#!/usr/bin/env python3
"""Cost of the paper's shear stage per 1 % of axial strain, per sample and inertial number
(issue 24, item 5; the estimates issue 20 plans its runs with).

    scripts/shear_cost.py STEP_BENCH_CSV [--polydem build/polydem] [--decks A1.2,A5,...]
                          [--inertial 5e-3,1e-3,1e-4,1e-5,1e-6] [--strain 0.01]
                          [--pressure 1e5] [--scaled N]

Per paper deck (inputs/paper/*.toml, at its own N and at the N given by --scaled):
  steps per 1 %      = 0.01 / (eps_dot * dt),  eps_dot = I_dmax sqrt(p'/rho) / d_max  (the triaxial
                       stage's axial rate, diameter "dmax"), dt = the deck's automatic time step
                       (read from `polydem DECK --check`, which does not depend on N);
  particle-steps     = N * steps;
  wall time          = particle-steps / rate, rate = the median particle-steps/s of the triaxial
                       stage measured by perf/step_bench.sh (method "triaxial" rows of
                       STEP_BENCH_CSV) at 1 x 1 and at 2 x 1 on the sample of that size ratio and
                       PSD; a sample without its own measurement takes that of the nearest measured
                       size ratio (marked "~").
Prints a Markdown table. The time step and rate are the only inputs; the strain needs no run."""
import argparse
import csv
import math
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

root = Path(__file__).resolve().parent.parent


def deck_values(deck):
    text = deck.read_text()
    def get(key, cast=float):
        m = re.search(rf"^{key}\s*=\s*\"?([^\"\s#]+)", text, re.M)
        return cast(m.group(1)) if m else None
    return {"psd": get("psd", str), "ratio": get("size_ratio"), "d_max": get("d_max"),
            "n": get("particles", int), "density": get("density")}


def timestep(polydem, deck):
    # --check refuses a used output directory: point it at an empty one.
    with tempfile.TemporaryDirectory() as scratch:
        run = subprocess.run([polydem, str(deck), "--check", "--set", "sample.particles=3000",
                              "--set", f'output.directory="{scratch}/check"'], capture_output=True, text=True)
    if run.returncode != 0:
        sys.exit(f"shear_cost.py: {polydem} {deck} --check failed:\n{run.stdout}{run.stderr}")
    out = run.stdout
    m = re.search(r"dt = 0\.1 sqrt\(m_min / K_max\) = ([0-9.e+-]+) s", out)
    if not m:
        sys.exit(f"shear_cost.py: no automatic time step in the --check output of {deck}")
    return float(m.group(1))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("csv")
    ap.add_argument("--polydem", default=str(root / "build" / "polydem"))
    ap.add_argument("--decks", default="A1.2,A2,A3,A5,A10,A20,B5,B10,B20")
    ap.add_argument("--inertial", default="5e-3,1e-3,1e-4,1e-5,1e-6")
    ap.add_argument("--strain", type=float, default=0.01)
    ap.add_argument("--pressure", type=float, default=1e5)
    ap.add_argument("--scaled", type=int, default=0, help="also the cost at this N")
    a = ap.parse_args()

    rates = {}
    for r in csv.DictReader(open(a.csv)):
        if r["code"] != "polydem" or r["method"] != "triaxial" or r["threads"] != "1" or "+" in r["psd"]:
            continue
        key = (r["psd"], float(r["size_ratio"]), "1x1" if r["ranks"] == "1" else f"{r['ranks']}x1")
        rates.setdefault(key, []).append(float(r["particle_steps_per_second"]))
    rates = {k: statistics.median(v) for k, v in rates.items()}
    if not rates:
        sys.exit(f"shear_cost.py: {a.csv} has no polydem triaxial rows at one thread per rank")
    layouts = sorted({k[2] for k in rates})

    def rate(psd, ratio, layout):
        psd_key = "log" if psd == "log-linear" else psd
        exact = rates.get((psd_key, ratio, layout))
        if exact:
            return exact, ""
        near = [k for k in rates if k[2] == layout]
        best = min(near, key=lambda k: (abs(math.log(k[1] / ratio)), k[0] != psd_key))
        return rates[best], "~"

    inertial = [float(x) for x in a.inertial.split(",")]
    print(f"| sample | N | dt (s) | I_dmax | steps per {100 * a.strain:g} % | particle-steps | "
          + " | ".join(f"wall {lay}" for lay in layouts) + " |")
    print("|---|---|---|---|---|---|" + "---|" * len(layouts))
    for name in a.decks.split(","):
        deck = root / "inputs" / "paper" / f"{name}.toml"
        v = deck_values(deck)
        dt = timestep(a.polydem, deck)
        sizes = [v["n"]] + ([a.scaled] if a.scaled else [])
        for n in sizes:
            for i in inertial:
                rate_axial = i * math.sqrt(a.pressure / v["density"]) / v["d_max"]
                steps = a.strain / (rate_axial * dt)
                ps = n * steps
                walls = []
                for lay in layouts:
                    r, mark = rate(v["psd"], v["ratio"], lay)
                    walls.append(f"{mark}{hours(ps / r)}")
                print(f"| {name} | {n} | {dt:.3g} | {i:g} | {steps:.3g} | {ps:.3g} | " + " | ".join(walls) + " |")
    print()
    print("rates (particle-steps/s, triaxial stage, median): "
          + ", ".join(f"{k[0]} {k[1]:g} {k[2]}: {v:.3g}" for k, v in sorted(rates.items())))


def hours(seconds):
    if seconds < 3600:
        return f"{seconds / 60:.3g} min"
    if seconds < 86400 * 2:
        return f"{seconds / 3600:.3g} h"
    return f"{seconds / 86400:.3g} d"


if __name__ == "__main__":
    main()

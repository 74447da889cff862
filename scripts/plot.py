#!/usr/bin/env python3
"""PNG plots of polydem runs: python3 scripts/plot.py RUN_DIR [--out DIR], or, for runs sheared at
several inertial numbers: python3 scripts/plot.py --series RUN_DIR... [--series RUN_DIR...] --out DIR

From RUN_DIR/thermo.csv: the time series of every known column present (energies, volume,
contacts, overlap, solid fraction), and, when the triaxial diagnostics are there, the paper's
Figures 6-8: stress ratio eta, volumetric strain eps_v and mechanical coordination number z_mech
against axial strain eps_1.  From the newest RUN_DIR/snapshot_*.h5: the normal contact force PDF
N/<N> on log axes (Figure 12) and the connectivity histogram, contacts per particle (Figure 13:
C <= 6 on a linear axis, C >= 6 on a log axis).  Inputs that do not exist are skipped with a
message.  From RUN_DIR/force_distribution.csv and connectivity.csv ([output] distribution_strains):
the same two figures with one curve per axial strain written (fig12_force_pdf_by_strain.png,
fig13_connectivity_by_strain.png).  Prints the path of every PNG written.  Needs Debian's python3-numpy and
python3-matplotlib; python3-h5py for the snapshot figures.

--series: one curve per --series group (e.g. one prepared sample, i.e. one PSD, sheared at several
inertial numbers; --label names the curves), each run one point, the paper's Figures 9-11, 14 and
15.  From each run's thermo.csv, shear stage (the last stage) only:
  * the state at the end of the shear, or at eps_1 = --strain (the paper's runs end at 2 %): the
    mean of eta, phi (solid_fraction), Z_mech and f_NR over the rows with eps_1 in
    [(1 - w) e, e], w = --window (default 0.25: the last quarter of the strain; 0: the value
    interpolated at e itself, the paper's point value);
  * the run's inertial numbers I_dmax, I_d50, I_dbar: the means over the shear stage of the
    columns i_dmax, i_d50, i_dbar (I = eps_1-dot d sqrt(rho/p), d = d_max, the median d_50 and the
    volume-weighted mean diameter of the particles with two or more contacts).
With a window, each value has an error bar: its standard deviation over the window (what the
value fluctuates by, and its drift there), normalised values the two runs' relative ones added in
quadrature; series.csv gives them as NAME_sd and NAME_normalised_sd.
Values are normalised by those of the group's reference run: as in the paper, the run whose I_dmax
is nearest 1e-3 (--reference VALUE picks another I_dmax; --reference smallest the quasi-static
end).  Figures: 9 eta, 10 phi, 11 Z_mech, 14 f_NR (normalised and raw), against I_dmax; 15 eta
against I_d50 and I_dbar; log I axes.  Also writes series.csv, the table behind the figures.
Seeds: groups labelled "NAME seed K" (one per seed of one sample, e.g. --label "A5 seed 2") are
drawn as one curve, NAME, through the mean over the seeds at each I_dmax (to 2 significant
digits), with bars of 1 standard deviation over the seeds (n - 1): the sample-to-sample scatter
the paper's bars show.  series.csv keeps a row per seed's run; series_seeds.csv gives the curve
(series, i_dmax, seeds, then NAME_mean and NAME_sd for every quantity, raw and normalised).
"""
import argparse
import csv
import glob
import os
import re
import statistics
import sys

try:
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")  # files only: no display needed
    import matplotlib.pyplot as plt
except ImportError as missing:
    print(f"plot.py: {missing}; install python3-numpy and python3-matplotlib", file=sys.stderr)
    sys.exit(77)

# thermo.csv columns: label with units, and whether a log axis suits them.
TIME_SERIES = {
    "kinetic_translational": ("translational kinetic energy (J)", True),
    "kinetic_rotational": ("rotational kinetic energy (J)", True),
    "kinetic_energy": ("kinetic energy (J)", True),
    "volume": ("box volume (m$^3$)", False),
    "contacts": ("contacts", False),
    "max_overlap": (r"max overlap $\delta/\min(r_i, r_j)$", False),
    "solid_fraction": (r"solid fraction $\phi$", False),
    "p": ("mean stress p (Pa)", False),
    "unbalanced_force": ("unbalanced force ratio", True),
}
# Figures 6-8 of the paper: against axial strain eps_1 (plotted in %).
STRAIN_FIGURES = [
    ("eta", r"stress ratio $\eta = q/p$", "fig6_eta.png", 1.0),
    ("eps_v", r"volumetric strain $\varepsilon_v$ (%)", "fig7_eps_v.png", 100.0),
    ("z_mech", r"mechanical coordination number $Z_{mech}$", "fig8_z_mech.png", 1.0),
]


def read_thermo(path):
    """Columns of thermo.csv as float arrays (non-numeric entries become NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if len(rows) < 2:
        return {}
    header = [h.strip() for h in rows[0]]
    columns = {name: [] for name in header}
    for row in rows[1:]:
        if len(row) != len(header):
            continue  # a partly written last line of a running job
        for name, value in zip(header, row):
            try:
                columns[name].append(float(value))
            except ValueError:
                columns[name].append(float("nan"))
    return {name: np.asarray(values) for name, values in columns.items()}


def save(fig, out_dir, name, written):
    path = os.path.join(out_dir, name)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)


def plot_thermo(run_dir, out_dir, written):
    path = os.path.join(run_dir, "thermo.csv")
    if not os.path.exists(path):
        print(f"plot.py: no {path}: skipping the thermo plots")
        return
    data = read_thermo(path)
    if "time" not in data or len(data["time"]) == 0:
        print(f"plot.py: {path} has no rows: skipping the thermo plots")
        return
    present = [name for name in TIME_SERIES if name in data]
    if present:
        cols = 2
        rows = (len(present) + cols - 1) // cols
        fig, axes = plt.subplots(rows, cols, figsize=(10, 3.2 * rows), squeeze=False)
        for ax, name in zip(axes.flat, present):
            label, log = TIME_SERIES[name]
            y = data[name]
            ax.plot(data["time"], y, lw=1.2)
            if log and np.any(y > 0):
                ax.set_yscale("log")
            ax.set_xlabel("time (s)")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[len(present):]:
            ax.axis("off")
        save(fig, out_dir, "thermo.png", written)
    strain = data.get("eps_1")
    if strain is None:
        print("plot.py: thermo.csv has no eps_1 column: skipping Figures 6-8 (stress ratio, "
              "volumetric strain, Z_mech against axial strain)")
        return
    # Strains are measured from the start of each stage: Figures 6-8 show the last stage (the
    # shear, in the paper's protocol), not the compression before it.
    rows = np.ones(len(strain), dtype=bool)
    if "stage" in data and len(data["stage"]) == len(strain):
        rows = data["stage"] == data["stage"][-1]
    for column, label, name, scale in STRAIN_FIGURES:
        if column not in data:
            print(f"plot.py: thermo.csv has no {column} column: skipping {name}")
            continue
        fig, ax = plt.subplots(figsize=(5.5, 4))
        ax.plot(100.0 * strain[rows], scale * data[column][rows], lw=1.4)
        ax.set_xlabel(r"axial strain $\varepsilon_1$ (%)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        save(fig, out_dir, name, written)


def latest_snapshot(run_dir):
    files = sorted(glob.glob(os.path.join(run_dir, "snapshot_*.h5")))
    files += sorted(glob.glob(os.path.join(run_dir, "snapshots", "snapshot_*.h5")))
    return files[-1] if files else None


def plot_snapshot(run_dir, out_dir, written):
    path = latest_snapshot(run_dir)
    if path is None:
        print(f"plot.py: no snapshot_*.h5 in {run_dir}: skipping Figures 12 and 13 "
              "(normal force PDF, connectivity)")
        return
    try:
        import h5py
    except ImportError:
        print("plot.py: python3-h5py is not installed: skipping Figures 12 and 13")
        return
    with h5py.File(path, "r") as f:
        step = int(f.attrs["step"])
        normal = np.asarray(f["contacts/normal_force_magnitude"][...])
        connectivity = np.asarray(f["particles/contacts"][...])
    name = os.path.basename(path)

    normal = normal[normal > 0]
    if normal.size >= 2:
        ratio = normal / normal.mean()
        edges = np.logspace(np.log10(ratio.min()), np.log10(ratio.max()), 31)
        pdf, edges = np.histogram(ratio, bins=edges, density=True)
        centres = np.sqrt(edges[1:] * edges[:-1])
        keep = pdf > 0
        fig, ax = plt.subplots(figsize=(5.5, 4))
        ax.loglog(centres[keep], pdf[keep], "o-", ms=4)
        ax.set_xlabel(r"normalised normal contact force $N/\langle N\rangle$")
        ax.set_ylabel("probability density")
        ax.set_title(f"{name} (step {step}, {normal.size} contacts)", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        save(fig, out_dir, "fig12_normal_force_pdf.png", written)
    else:
        print(f"plot.py: {name} has fewer than two compressive contacts: skipping Figure 12")

    if connectivity.size > 0:
        values, counts = np.unique(connectivity, return_counts=True)
        frequency = counts / connectivity.size
        fig, (low, high) = plt.subplots(1, 2, figsize=(10, 4))
        small = values <= 6
        low.bar(values[small], frequency[small], width=0.8)
        low.set_xlabel("connectivity C (contacts per particle)")
        low.set_ylabel("relative frequency")
        low.set_title(r"$C \leq 6$", fontsize=9)
        large = values >= 6
        if np.any(large):
            high.bar(values[large], frequency[large], width=0.8)
            high.set_yscale("log")
        high.set_xlabel("connectivity C (contacts per particle)")
        high.set_ylabel("relative frequency")
        high.set_title(r"$C \geq 6$ (log scale)", fontsize=9)
        fig.suptitle(f"{name} (step {step}, {connectivity.size} particles)", fontsize=9)
        save(fig, out_dir, "fig13_connectivity.png", written)


def read_table(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in (rows[0].keys() if rows else [])}


def plot_distributions(run_dir, out_dir, written):
    """Figures 12 and 13 at every strain of [output] distribution_strains, one curve each."""
    forces_path = os.path.join(run_dir, "force_distribution.csv")
    links_path = os.path.join(run_dir, "connectivity.csv")
    if not os.path.exists(forces_path) or not os.path.exists(links_path):
        print(f"plot.py: no force_distribution.csv / connectivity.csv in {run_dir}: skipping the "
              "distributions by strain ([output] distribution_strains)")
        return
    forces, links = read_table(forces_path), read_table(links_path)
    if not forces or not links:
        print(f"plot.py: the distribution files in {run_dir} have no rows: skipping them")
        return
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for step in np.unique(forces["step"]):
        rows = (forces["step"] == step) & (forces["pdf"] > 0) & (forces["bin_lo"] >= 0)
        centres = 0.5 * (forces["bin_lo"][rows] + forces["bin_hi"][rows])
        strain = forces["axial_strain"][rows][0] if np.any(rows) else 0.0
        ax.semilogy(centres, forces["pdf"][rows], "o-", ms=3, label=rf"$\varepsilon_1$ = {100 * strain:.2f} %")
    ax.set_xlabel(r"normalised normal contact force $N/\langle N\rangle$")
    ax.set_ylabel("probability density")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    save(fig, out_dir, "fig12_force_pdf_by_strain.png", written)

    fig, ax = plt.subplots(figsize=(5.5, 4))
    steps = np.unique(links["step"])
    width = 0.8 / len(steps)
    for k, step in enumerate(steps):
        rows = links["step"] == step
        strain = links["axial_strain"][rows][0]
        ax.bar(links["contacts_per_particle"][rows] + (k - 0.5 * (len(steps) - 1)) * width, links["fraction"][rows],
               width=width, label=rf"$\varepsilon_1$ = {100 * strain:.2f} %")
    ax.set_yscale("log")
    ax.set_xlabel("connectivity C (contacts per particle)")
    ax.set_ylabel("fraction of particles")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    save(fig, out_dir, "fig13_connectivity_by_strain.png", written)


# --series: Figures 9-11 and 14-15 of the paper, quantities at the end of the shear against I.
INERTIAL = {
    "i_dmax": r"inertial number $I_{d_\mathrm{max}} = \dot\varepsilon_1 d_\mathrm{max}\sqrt{\rho/p}$ (-)",
    "i_d50": r"inertial number $I_{d_{50}} = \dot\varepsilon_1 d_{50}\sqrt{\rho/p}$ (-)",
    "i_dbar": r"inertial number $I_{\bar d} = \dot\varepsilon_1 \bar d\sqrt{\rho/p}$ (-)",
}
# thermo column: symbol (matplotlib mathtext), plain-text name for series.csv.
SERIES_QUANTITIES = {
    "eta": (r"\eta", "eta"),
    "solid_fraction": (r"\phi", "phi"),
    "z_mech": (r"Z_\mathrm{mech}", "z_mech"),
    "f_nr": (r"f_\mathrm{NR}", "f_nr"),
}


def summarise_run(run_dir, strain, window):
    """One run's point: a dict of the inertial numbers and quantities, or a reason string."""
    path = os.path.join(run_dir, "thermo.csv")
    if not os.path.exists(path):
        return f"no {path}"
    data = read_thermo(path)
    needed = ["eps_1"] + list(INERTIAL) + list(SERIES_QUANTITIES)
    missing = [c for c in needed if c not in data]
    if missing:
        return f"{path} has no column {', '.join(missing)}"
    strain_col = data["eps_1"]
    rows = np.isfinite(strain_col)
    if "stage" in data and len(data["stage"]) == len(strain_col) and len(strain_col) > 0:
        rows &= data["stage"] == data["stage"][-1]
    if np.count_nonzero(rows) < 2:
        return f"{path}: fewer than two rows in the shear (last) stage"
    order = np.argsort(strain_col[rows], kind="stable")
    eps = strain_col[rows][order]
    reached = eps[-1]
    if reached <= 0:
        return f"{path}: the last stage has no compressive axial strain (eps_1 <= 0)"
    target = reached if strain is None else strain
    if target > reached * (1 + 1e-6):
        return (f"{path}: the shear reached eps_1 = {100 * reached:.3g} %, short of --strain "
                f"{100 * target:.3g} %")
    point = {"run": run_dir, "eps_1": target, "eps_1_reached": reached}
    in_window = (eps >= (1.0 - window) * target) & (eps <= target * (1 + 1e-12)) if window > 0 else None
    for column in SERIES_QUANTITIES:
        y = data[column][rows][order]
        if in_window is not None and np.count_nonzero(in_window & np.isfinite(y)) > 0:
            point[column] = float(np.nanmean(y[in_window]))
            point[column + "_sd"] = float(np.nanstd(y[in_window]))
        else:
            point[column] = float(np.interp(target, eps, y))
            point[column + "_sd"] = float("nan")
    for column in INERTIAL:
        values = data[column][rows]
        values = values[np.isfinite(values) & (values > 0)]
        if values.size == 0:
            return f"{path}: no positive {column} in the shear stage"
        point[column] = float(np.mean(values))
    return point


def reference_index(points, reference):
    """Index of the group's reference run (see the module docstring for --reference)."""
    imax = np.array([p["i_dmax"] for p in points])
    if reference == "smallest":
        return int(np.argmin(imax))
    return int(np.argmin(np.abs(np.log10(imax) - np.log10(reference))))


def parse_reference(text):
    if text == "smallest":
        return text
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value > 0:
        raise argparse.ArgumentTypeError(f"--reference: 'smallest' or a positive I_dmax, not {text!r}")
    return value


def default_label(run_dirs, k):
    parent = os.path.commonpath([os.path.abspath(d) for d in run_dirs]) if run_dirs else ""
    if len(run_dirs) > 1 and parent not in ("", os.sep):
        return os.path.basename(parent)
    return f"series {k + 1}"


SEED_LABEL = re.compile(r"(.*\S)\s+seed\s+(\d+)")


def merge_seeds(curves):
    """The curves to draw: those labelled "NAME seed K" merged into one curve per NAME, whose
    point at each I_dmax (2 significant digits) holds the mean over the seeds of every value and,
    as its error bar, their standard deviation (n - 1; nan for one seed)."""
    out, seeds = [], {}
    for label, points, ref in curves:
        m = SEED_LABEL.fullmatch(label)
        if m is None:
            out.append((label, points, ref))
        else:
            if m.group(1) not in seeds:
                seeds[m.group(1)] = []
                out.append((m.group(1), None, None))  # placeholder, in the order first seen
            seeds[m.group(1)].append(points)
    merged = []
    for label, points, ref in out:
        if points is not None:
            merged.append((label, points, ref))
            continue
        at = {}
        for seed_points in seeds[label]:
            for p in seed_points:
                at.setdefault(float(f"{p['i_dmax']:.2g}"), []).append(p)
        curve = []
        for _, same in sorted(at.items()):
            q = {"run": f"{len(same)} seeds", "seeds": len(same)}
            for c in list(INERTIAL):
                q[c] = statistics.fmean(p[c] for p in same)
            for column in SERIES_QUANTITIES:
                for suffix in ("", "_norm"):
                    values = [p[column + suffix] for p in same]
                    q[column + suffix] = statistics.fmean(values)
                    q[column + suffix + "_sd"] = statistics.stdev(values) if len(values) > 1 else float("nan")
            curve.append(q)
        print(f"plot.py: series {label!r}: {len(seeds[label])} seeds drawn as their mean, "
              "bars 1 sd over the seeds")
        merged.append((f"{label} ({len(seeds[label])} seeds)", curve, None))
    return merged


def write_seed_table(drawn, path, written):
    with open(path, "w", newline="") as f:
        out = csv.writer(f)
        head = ["series", "i_dmax", "seeds"]
        for column, (_, name) in SERIES_QUANTITIES.items():
            head += [name + "_mean", name + "_sd", name + "_normalised_mean", name + "_normalised_sd"]
        out.writerow(head)
        for label, points, _ in drawn:
            for p in points:
                if "seeds" not in p:
                    continue
                row = [label, f"{p['i_dmax']:.6g}", p["seeds"]]
                for column in SERIES_QUANTITIES:
                    row += [f"{p[column]:.6g}", f"{p[column + '_sd']:.6g}", f"{p[column + '_norm']:.6g}",
                            f"{p[column + '_norm_sd']:.6g}"]
                out.writerow(row)
    written.append(path)


def curve_style(k):
    """Colour, marker and line of curve k: the ten default colours, then the same colours with
    another marker and line, so that more than ten curves stay apart."""
    return {"color": f"C{k % 10}", "marker": "osD^v"[k // 10 % 5], "ls": ("-", "--", ":", "-.")[k // 10 % 4]}


def plot_series(groups, labels, out_dir, strain, window, reference, written):
    """groups: lists of run directories; each group becomes one curve.  Returns an exit status."""
    curves = []
    for label, run_dirs in zip(labels, groups):
        points = []
        for run_dir in run_dirs:
            point = summarise_run(run_dir, strain, window)
            if isinstance(point, str):
                print(f"plot.py: skipping {run_dir}: {point}")
            else:
                points.append(point)
        if not points:
            print(f"plot.py: series {label!r}: no usable runs")
            continue
        points.sort(key=lambda p: p["i_dmax"])
        ref = points[reference_index(points, reference)]
        if len(points) < 2:
            print(f"plot.py: series {label!r} has a single run: its normalised values are all 1")
        if reference != "smallest" and abs(np.log10(ref["i_dmax"] / reference)) > 0.5:
            print(f"plot.py: series {label!r}: no run near I_dmax = {reference:g}; normalising by the "
                  f"nearest, I_dmax = {ref['i_dmax']:.3g}")
        for p in points:
            for column in SERIES_QUANTITIES:
                p[column + "_norm"] = p[column] / ref[column] if ref[column] != 0 else float("nan")
                # The error bar: the fluctuation (1 sd) over the window of the run and of the
                # reference run, added in quadrature (the reference's own bar: its own sd).
                rel = (p[column + "_sd"] / p[column]) ** 2 if p[column] != 0 else float("nan")
                if p is not ref and ref[column] != 0:
                    rel += (ref[column + "_sd"] / ref[column]) ** 2
                p[column + "_norm_sd"] = abs(p[column + "_norm"]) * float(np.sqrt(rel))
        reached = [p["eps_1"] for p in points]
        if max(reached) > 1.1 * min(reached):
            print(f"plot.py: series {label!r}: the runs are compared at different axial strains "
                  f"({100 * min(reached):.3g} to {100 * max(reached):.3g} %); --strain sets one")
        curves.append((label, points, ref))
    if not curves:
        return 1
    drawn = merge_seeds(curves)
    if len(drawn) != len(curves):
        write_seed_table(drawn, os.path.join(out_dir, "series_seeds.csv"), written)

    table = os.path.join(out_dir, "series.csv")
    with open(table, "w", newline="") as f:
        out = csv.writer(f)
        head = ["series", "run", "reference", "eps_1"] + list(INERTIAL)
        for column, (_, name) in SERIES_QUANTITIES.items():
            head += [name, name + "_normalised"]
        for column, (_, name) in SERIES_QUANTITIES.items():
            head += [name + "_sd", name + "_normalised_sd"]
        out.writerow(head)
        for label, points, ref in curves:
            for p in points:
                row = [label, p["run"], int(p is ref), f"{p['eps_1']:.6g}"]
                row += [f"{p[c]:.6g}" for c in INERTIAL]
                for column in SERIES_QUANTITIES:
                    row += [f"{p[column]:.6g}", f"{p[column + '_norm']:.6g}"]
                for column in SERIES_QUANTITIES:
                    row += [f"{p[column + '_sd']:.6g}", f"{p[column + '_norm_sd']:.6g}"]
                out.writerow(row)

    if strain is None:
        at = r"end of shear"
    else:
        at = rf"$\varepsilon_1$ = {100 * strain:.3g} %"
    how = (f"mean over the last {100 * window:.3g} % of the strain, bars 1 sd over it" if window > 0
           else "point value")
    ref_text = (r"the smallest $I_{d_\mathrm{max}}$" if reference == "smallest"
                else rf"$I_{{d_\mathrm{{max}}}}$ nearest {reference:g}")
    title = f"at {at} ({how});\nnormalised by the run at {ref_text}"

    labels_given = any(not label.startswith("series ") for label, _, _ in curves)

    def draw(ax, x_column, column, normalised):
        for k, (label, points, ref) in enumerate(drawn):
            style = curve_style(k)
            x = [p[x_column] for p in points]
            y = [p[column + "_norm"] if normalised else p[column] for p in points]
            err = [p[column + ("_norm_sd" if normalised else "_sd")] for p in points]
            if all(np.isfinite(err)):
                ax.errorbar(x, y, yerr=err, ms=5, lw=1.2, capsize=3, label=label, **style)
            else:
                ax.plot(x, y, ms=5, lw=1.2, label=label, **style)
        ax.set_xscale("log")
        ax.set_xlabel(INERTIAL[x_column])
        symbol = SERIES_QUANTITIES[column][0]
        if normalised:
            ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
            ax.set_ylabel(rf"normalised ${symbol}\,/\,{symbol}^\mathrm{{ref}}$ (-)")
        else:
            ax.set_ylabel(rf"${symbol}$ (-)")
        ax.grid(alpha=0.3, which="both")
        if len(curves) > 1 or labels_given:
            ax.legend(fontsize=8)

    for column, name in (("eta", "fig9_eta_vs_I.png"), ("solid_fraction", "fig10_phi_vs_I.png"),
                         ("z_mech", "fig11_z_mech_vs_I.png")):
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        draw(ax, "i_dmax", column, True)
        ax.set_title(title, fontsize=7)
        save(fig, out_dir, name, written)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.2))
    draw(a, "i_dmax", "f_nr", True)
    a.set_title("(a) normalised", fontsize=9)
    draw(b, "i_dmax", "f_nr", False)
    b.set_title("(b) raw values", fontsize=9)
    fig.suptitle(title, fontsize=8)
    save(fig, out_dir, "fig14_f_nr_vs_I.png", written)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
    draw(a, "i_d50", "eta", True)
    a.set_title(r"(a) $I_{d_{50}}$", fontsize=9)
    draw(b, "i_dbar", "eta", True)
    b.set_title(r"(b) $I_{\bar d}$", fontsize=9)
    fig.suptitle(title, fontsize=8)
    save(fig, out_dir, "fig15_eta_vs_I_d50_dbar.png", written)
    written.append(table)
    return 0


def main():
    parser = argparse.ArgumentParser(description=" ".join(__doc__.splitlines()[:2]),
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="\n".join(__doc__.splitlines()[2:]))
    parser.add_argument("run_dir", nargs="?", help="a polydem output directory")
    parser.add_argument("--out", help="where the PNGs go (default: RUN_DIR/plots; required with --series)")
    parser.add_argument("--series", nargs="+", action="append", metavar="RUN_DIR",
                        help="output directories of runs at several inertial numbers: one curve; repeat "
                             "for more curves")
    parser.add_argument("--label", action="append", help="the name of each --series curve, in order")
    parser.add_argument("--strain", type=float,
                        help="axial strain eps_1 at which to compare the runs (e.g. 0.02, the paper's); "
                             "default: the end of each run's shear")
    parser.add_argument("--window", type=float, default=0.25,
                        help="average over eps_1 in [(1 - WINDOW) e, e] (default 0.25; 0: the value at e)")
    parser.add_argument("--reference", type=parse_reference, default=1e-3,
                        help="normalise by the run whose I_dmax is nearest this value (default 1e-3, the "
                             "paper's), or 'smallest'")
    args = parser.parse_args()
    if args.series:
        if args.run_dir is not None:
            parser.error("give either RUN_DIR or --series, not both")
        if not args.out:
            parser.error("--series needs --out DIR")
        if args.label and len(args.label) != len(args.series):
            parser.error(f"{len(args.label)} --label for {len(args.series)} --series")
        if not 0.0 <= args.window < 1.0:
            parser.error("--window must be in [0, 1)")
        if args.strain is not None and not args.strain > 0:
            parser.error("--strain must be positive")
        for run_dir in (d for group in args.series for d in group):
            if not os.path.isdir(run_dir):
                print(f"plot.py: {run_dir} is not a directory", file=sys.stderr)
                return 2
        labels = args.label or [default_label(group, k) for k, group in enumerate(args.series)]
        os.makedirs(args.out, exist_ok=True)
        written = []
        status = plot_series(args.series, labels, args.out, args.strain, args.window, args.reference, written)
        for path in written:
            print(path)
        if status != 0:
            print("plot.py: no run of the series could be plotted", file=sys.stderr)
        return status
    if args.run_dir is None:
        parser.error("give RUN_DIR, or --series RUN_DIR...")
    if not os.path.isdir(args.run_dir):
        print(f"plot.py: {args.run_dir} is not a directory", file=sys.stderr)
        return 2
    out_dir = args.out or os.path.join(args.run_dir, "plots")
    os.makedirs(out_dir, exist_ok=True)
    written = []
    plot_thermo(args.run_dir, out_dir, written)
    plot_snapshot(args.run_dir, out_dir, written)
    plot_distributions(args.run_dir, out_dir, written)
    for path in written:
        print(path)
    if not written:
        print(f"plot.py: nothing to plot in {args.run_dir}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

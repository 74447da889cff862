#!/usr/bin/env python3
"""PNG plots of a polydem run: python3 scripts/plot.py RUN_DIR [--out DIR]

From RUN_DIR/thermo.csv: the time series of every known column present (energies, volume,
contacts, overlap, solid fraction), and, when the triaxial diagnostics are there, the paper's
Figures 6-8: stress ratio eta, volumetric strain eps_v and mechanical coordination number z_mech
against axial strain eps_1.  From the newest RUN_DIR/snapshot_*.h5: the normal contact force PDF
N/<N> on log axes (Figure 12) and the connectivity histogram, contacts per particle (Figure 13:
C <= 6 on a linear axis, C >= 6 on a log axis).  Inputs that do not exist are skipped with a
message.  Prints the path of every PNG written.  Needs Debian's python3-numpy and
python3-matplotlib; python3-h5py for the snapshot figures.
"""
import argparse
import csv
import glob
import os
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


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a polydem output directory")
    parser.add_argument("--out", help="where the PNGs go (default: RUN_DIR/plots)")
    args = parser.parse_args()
    if not os.path.isdir(args.run_dir):
        print(f"plot.py: {args.run_dir} is not a directory", file=sys.stderr)
        return 2
    out_dir = args.out or os.path.join(args.run_dir, "plots")
    os.makedirs(out_dir, exist_ok=True)
    written = []
    plot_thermo(args.run_dir, out_dir, written)
    plot_snapshot(args.run_dir, out_dir, written)
    for path in written:
        print(path)
    if not written:
        print(f"plot.py: nothing to plot in {args.run_dir}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

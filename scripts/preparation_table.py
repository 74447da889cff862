#!/usr/bin/python3
"""The table of scripts/preparation_study.sh's runs (issue 20, item 1).

    /usr/bin/python3 scripts/preparation_table.py OUT_ROOT [label ...] > table.md

For each run (OUT_ROOT/label): the state at the end of stages 1-4 as polydem printed it (steps,
phi, Z, Z_mech, unbalanced force; "no eq." where the stage used its max_steps), the rattler rules
of scripts/coordination.py on the stage-2 checkpoint (the paper decks' prepared sample), and the
run's wall time. Also writes OUT_ROOT/preparation.csv with every number.
"""
import csv, glob, os, re, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import coordination  # noqa: E402
import h5py  # noqa: E402
import numpy as np  # noqa: E402

EQ = re.compile(r"at equilibrium after (\d+) steps: p = \S+ Pa, phi = ([0-9.]+), Z = ([0-9.]+), "
                r"Z_mech = ([0-9.]+), unbalanced force (\S+)")
NO = re.compile(r"no equilibrium within max_steps = (\d+) \(last check: p = \S+ Pa, unbalanced force (\S+)\)")


def stages(log):
    out = []
    for line in open(log):
        if m := EQ.search(line):
            out.append({"steps": int(m[1]), "phi": float(m[2]), "z": float(m[3]), "z_mech": float(m[4]),
                        "uf": float(m[5]), "eq": True})
        elif m := NO.search(line):
            out.append({"steps": int(m[1]), "uf": float(m[2]), "eq": False})
    return out


def main(argv):
    root = argv[0]
    labels = argv[1:] or sorted(os.path.basename(d) for d in glob.glob(os.path.join(root, "*")) if os.path.isdir(d))
    rows = []
    for label in labels:
        d = os.path.join(root, label)
        if not os.path.exists(os.path.join(d, "log")):
            continue
        st = stages(os.path.join(d, "log"))
        ckpts = []
        for line in open(os.path.join(d, "log")):
            if m := re.search(r"end of stage (\d+): checkpoint (\S+)", line):
                ckpts.append(m[2])
        row = {"label": label, "wall_s": open(os.path.join(d, "wall_s")).read().strip()
               if os.path.exists(os.path.join(d, "wall_s")) else ""}
        for i, s in enumerate(st, 1):
            for k, v in s.items():
                row[f"s{i}_{k}"] = v
        if len(ckpts) >= 2:
            m = coordination.measures(ckpts[1])
            row.update({f"s2_{k}": v for k, v in m.items() if k in ("Z_mech_iter2", "f_iter2", "f_NR")})
            with h5py.File(ckpts[1], "r") as f:  # the representative volume
                d = 2.0 * np.asarray(f["particles/radius"])
                row["box_over_dmax"] = float(np.cbrt(np.prod(f.attrs["box_length"]))) / d.max()
                row["n_large"] = int((d >= 0.8 * d.max()).sum())
        rows.append(row)
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k != "label", k))
    with open(os.path.join(root, "preparation.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)

    def cell(r, i):
        if f"s{i}_steps" not in r:
            return "–"
        if not r.get(f"s{i}_eq"):
            return f"no eq. ({r[f's{i}_steps']} steps, uf {r[f's{i}_uf']:.1e})"
        return f"{r[f's{i}_phi']:.4f} / {r[f's{i}_z']:.3f} / {r[f's{i}_z_mech']:.3f}"

    print("| run | end of stage 1 (compression): φ / Z / Z_mech | stage 2 (μ 0.3, uf 1e-2) | stage 3 (uf 1e-3) "
          "| stage 4 (uf 1e-4) | Z_mech iterative, stage 2 | f_NR stage 2 | L/d_max | N(d ≥ 0.8 d_max) "
          "| steps 1+2 | wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        it = f"{r['s2_Z_mech_iter2']:.3f}" if "s2_Z_mech_iter2" in r else "–"
        fnr = f"{r['s2_f_NR']:.3f}" if "s2_f_NR" in r else "–"
        steps = r.get("s1_steps", 0) + r.get("s2_steps", 0)
        rve = f"{r['box_over_dmax']:.1f} | {r['n_large']}" if "box_over_dmax" in r else "– | –"
        print(f"| {r['label']} | {cell(r, 1)} | {cell(r, 2)} | {cell(r, 3)} | {cell(r, 4)} | {it} | {fnr} "
              f"| {rve} | {steps} | {r['wall_s']} |")


if __name__ == "__main__":
    main(sys.argv[1:])

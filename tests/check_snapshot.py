#!/usr/bin/env python3
"""Reads a polydem snapshot series with h5py and xml.etree, as a user's script would:
python3 tests/check_snapshot.py DIR.  Checks the documented layout of every snapshot_*.h5
(src/io/hdf5_snapshot.hpp) and that DIR/polydem.xmf is a temporal collection whose every
DataItem names an existing dataset of the declared shape.  Exit 77 (CTest: skipped) without h5py.
"""
import glob
import os
import sys
import xml.etree.ElementTree as ET

try:
    import h5py
    import numpy as np
except ImportError as missing:
    print(f"check_snapshot.py: {missing}: install python3-h5py", file=sys.stderr)
    sys.exit(77)

PARTICLES = {"id": 1, "position": 3, "velocity": 3, "angular_velocity": 3, "radius": 1, "level": 1,
             "contacts": 1, "force": 3}
CONTACTS = {"id_i": 1, "id_j": 1, "normal_force": 3, "normal_force_magnitude": 1, "tangential_force": 3,
            "overlap": 1, "branch": 3}
ATTRIBUTES = ["format_version", "units", "step", "time", "timestep", "box_lo", "box_length", "strain_rate",
              "particles", "contacts"]


def fail(message):
    print(f"check_snapshot.py: FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def shape_of(rows, columns):
    return (rows,) if columns == 1 else (rows, columns)


def check_file(path):
    with h5py.File(path, "r") as f:
        for a in ATTRIBUTES:
            if a not in f.attrs:
                fail(f"{path}: attribute {a} missing")
        units = f.attrs["units"]
        units = units.decode() if isinstance(units, bytes) else str(units)
        if units != "SI":
            fail(f"{path}: units = {units!r}")
        n, m = int(f.attrs["particles"]), int(f.attrs["contacts"])
        for group, fields, rows in (("particles", PARTICLES, n), ("contacts", CONTACTS, m)):
            for name, columns in fields.items():
                key = f"{group}/{name}"
                if key not in f:
                    fail(f"{path}: dataset /{key} missing")
                if f[key].shape != shape_of(rows, columns):
                    fail(f"{path}: /{key} has shape {f[key].shape}, expected {shape_of(rows, columns)}")
        ids = f["particles/id"][...]
        if len(np.unique(ids)) != n:
            fail(f"{path}: particle ids are not unique")
        lo, length = f.attrs["box_lo"], f.attrs["box_length"]
        x = f["particles/position"][...]
        if n and (np.any(x < lo - 1e-12 * length) or np.any(x > lo + length * (1 + 1e-12))):
            fail(f"{path}: positions outside the box")
        if m:
            known = set(ids.tolist())
            if not set(f["contacts/id_i"][...].tolist()) <= known or not set(f["contacts/id_j"][...].tolist()) <= known:
                fail(f"{path}: a contact names an unknown particle")
            if np.any(f["contacts/overlap"][...] <= 0):
                fail(f"{path}: a contact without overlap")
            total = int(f["particles/contacts"][...].sum())
            if total != 2 * m:
                fail(f"{path}: contacts per particle sum to {total}, expected 2 x {m}")
        return int(f.attrs["step"]), float(f.attrs["time"]), n


def check_xdmf(directory, snapshots):
    path = os.path.join(directory, "polydem.xmf")
    if not os.path.exists(path):
        fail(f"{path} missing")
    root = ET.parse(path).getroot()
    collection = root.find("Domain/Grid")
    if collection is None or collection.get("CollectionType") != "Temporal":
        fail(f"{path}: no temporal collection")
    grids = collection.findall("Grid")
    if len(grids) != len(snapshots):
        fail(f"{path}: {len(grids)} grids for {len(snapshots)} snapshot files")
    times = []
    for grid in grids:
        times.append(float(grid.find("Time").get("Value")))
        topology = grid.find("Topology")
        if topology.get("TopologyType") != "Polyvertex":
            fail(f"{path}: topology {topology.get('TopologyType')}")
        names = {a.get("Name") for a in grid.findall("Attribute")}
        if "radius" not in names:
            fail(f"{path}: no radius attribute for sphere glyphs")
        for item in grid.iter("DataItem"):
            file_name, dataset = item.text.strip().split(":")
            dims = tuple(int(d) for d in item.get("Dimensions").split())
            with h5py.File(os.path.join(directory, file_name), "r") as f:
                if dataset not in f:
                    fail(f"{path}: {file_name}:{dataset} does not exist")
                if f[dataset].shape != dims:
                    fail(f"{path}: {file_name}:{dataset} has shape {f[dataset].shape}, the sidecar says {dims}")
    if times != sorted(times):
        fail(f"{path}: times not increasing")
    expected = sorted(t for _, t, _ in snapshots)
    if not np.allclose(times, expected, rtol=1e-15, atol=0.0):
        fail(f"{path}: times {times} differ from the files' {expected}")


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    directory = sys.argv[1]
    files = sorted(glob.glob(os.path.join(directory, "snapshot_*.h5")))
    if not files:
        fail(f"no snapshot_*.h5 in {directory}")
    snapshots = [check_file(p) for p in files]
    check_xdmf(directory, snapshots)
    print(f"check_snapshot.py: {len(files)} snapshots and polydem.xmf in {directory}: layout OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())

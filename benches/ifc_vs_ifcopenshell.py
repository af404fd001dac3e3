#!/usr/bin/env python3
"""Compares plumb's IFC geometry with IfcOpenShell's, element by element.

For every element of `plumb surfaces --design FILE --json` (matched by GlobalId), the
bounding box (within 1 mm per coordinate) and `raw_area_m2` (within 0.5 %) are compared with
IfcOpenShell's triangulation in world coordinates (openings applied, as plumb does).

Usage: benches/ifc_vs_ifcopenshell.sh [FILE.ifc ...]   (the runner makes the venv)
       python3 benches/ifc_vs_ifcopenshell.py PLUMB_BINARY FILE.ifc ...
"""
import json
import subprocess
import sys

import numpy as np
import ifcopenshell
import ifcopenshell.geom


def ios_elements(path):
    f = ifcopenshell.open(path)
    s = ifcopenshell.geom.settings()
    s.set("use-world-coords", True)
    out = {}
    it = ifcopenshell.geom.iterator(s, f, include=None)
    if not it.initialize():
        return out
    while True:
        shape = it.get()
        v = np.array(shape.geometry.verts, dtype=float).reshape(-1, 3)
        t = np.array(shape.geometry.faces, dtype=int).reshape(-1, 3)
        if len(v) and len(t):
            a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
            area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum()
            out[shape.guid] = (v.min(axis=0), v.max(axis=0), area)
        if not it.next():
            break
    return out


def compare(plumb, path):
    doc = json.loads(subprocess.run([plumb, "surfaces", "--design", path, "--json"],
                                    check=True, capture_output=True, text=True).stdout)
    ios = ios_elements(path)
    rows, missing = [], []
    for e in doc["elements"]:
        g = e.get("ifc_guid")
        if g not in ios:
            missing.append(e["name"])
            continue
        lo, hi, area = ios[g]
        db = max(np.abs(np.array(e["bbox_min"]) - lo).max(), np.abs(np.array(e["bbox_max"]) - hi).max())
        da = abs(e["raw_area_m2"] - area) / max(area, 1e-12)
        rows.append((e["name"], e.get("ifc_class"), db, da, e["raw_area_m2"], area))
    ok = [r for r in rows if r[2] <= 0.001 and r[3] <= 0.005]
    print(f"{path}: {len(doc['elements'])} plumb elements, {len(ios)} IfcOpenShell shapes, "
          f"{len(rows)} compared, {len(ok)} pass (bbox <= 1 mm and area <= 0.5 %), "
          f"{len(missing)} without an IfcOpenShell shape")
    if rows:
        print(f"   largest differences: bbox {max(r[2] for r in rows)*1000:.4f} mm, "
              f"area {max(r[3] for r in rows)*100:.4f} %")
    bad = sorted((r for r in rows if r not in ok), key=lambda r: -max(r[2] / 0.001, r[3] / 0.005))
    for r in bad[:8]:
        print(f"   worst: {r[0]} ({r[1]}): bbox off {r[2]*1000:.1f} mm, area {r[4]:.3f} vs {r[5]:.3f} m2 ({r[3]*100:.2f} %)")
    return len(ok), len(rows)


if __name__ == "__main__":
    plumb = sys.argv[1]
    total = [0, 0]
    for p in sys.argv[2:]:
        a, b = compare(plumb, p)
        total[0] += a
        total[1] += b
    print(f"all files: {total[0]}/{total[1]} elements agree")

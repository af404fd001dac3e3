"""Open3D side of benches/peers.sh: the same stages plumb runs, on the same files.

python peers.py readvoxel FILE.las|laz [CELL]   laspy read + Open3D voxel_down_sample
python peers.py sor FILE.ply [K SIGMA]          remove_statistical_outlier
python peers.py icp SRC.ply TGT.ply TRUTH.txt   point-to-plane ICP from identity, coarse to fine
python peers.py summary RESULTS.tsv             ratios of the timed runs

Each stage prints one line `RESULT key=value ...` like examples/peer.rs.
"""

import os
import sys
import time

import numpy as np


def readvoxel(path, cell=0.02):
    import laspy
    import open3d as o3d

    t = time.perf_counter()
    las = laspy.read(path)
    xyz = np.vstack((las.x, las.y, las.z)).T
    n = len(xyz)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))
    del xyz, las
    down = pc.voxel_down_sample(float(cell))
    secs = time.perf_counter() - t
    print(f"RESULT stage=readvoxel points={n} voxels={len(down.points)} secs={secs:.3f}")


def sor(path, k=16, sigma=2.0):
    import open3d as o3d

    pc = o3d.io.read_point_cloud(path)
    t = time.perf_counter()
    kept, _ = pc.remove_statistical_outlier(int(k), float(sigma))
    secs = time.perf_counter() - t
    n = len(pc.points)
    print(f"RESULT stage=sor points={n} kept={len(kept.points)} removed={n - len(kept.points)} secs={secs:.3f}")


def transform_error(truth, got):
    d = truth @ np.linalg.inv(got)
    cos = np.clip((np.trace(d[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
    return np.degrees(np.arccos(cos)), np.linalg.norm(d[:3, 3])


def icp(src_path, tgt_path, truth_path):
    import open3d as o3d

    reg = o3d.pipelines.registration
    src = o3d.io.read_point_cloud(src_path)
    tgt = o3d.io.read_point_cloud(tgt_path)
    t = time.perf_counter()
    tgt.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(16))
    current = np.eye(4)
    iterations = 0
    # Coarse to fine, as a user without an initial guess would run it.
    for dist in (0.3, 0.1, 0.03):
        r = reg.registration_icp(
            src,
            tgt,
            dist,
            current,
            reg.TransformationEstimationPointToPlane(),
            reg.ICPConvergenceCriteria(max_iteration=30),
        )
        current = r.transformation
        iterations += 30
    secs = time.perf_counter() - t
    rot, tr = transform_error(np.loadtxt(truth_path), current)
    print(
        f"RESULT stage=icp points={len(src.points)} secs={secs:.3f} "
        f"rot_err_deg={rot:.5f} trans_err_m={tr:.5f} fitness={r.fitness:.4f} rmse={r.inlier_rmse:.5f}"
    )


def summary(path):
    rows = {}
    for line in open(path):
        label, wall, rss_kb, stage_secs, extra = (line.rstrip("\n").split("\t") + [""] * 5)[:5]
        rows[label] = {
            "wall": float(wall),
            "rss": int(rss_kb) / 1024.0,
            "stage": float(stage_secs) if stage_secs else None,
            "extra": extra,
        }
    print(f"{'run':<34} {'wall s':>8} {'stage s':>8} {'peak RSS MiB':>13}  extra")
    for label, r in rows.items():
        stage = f"{r['stage']:.2f}" if r["stage"] is not None else "-"
        print(f"{label:<34} {r['wall']:>8.2f} {stage:>8} {r['rss']:>13.0f}  {r['extra']}")

    def ratio(a, b, what, key="wall"):
        # The scaling sizes run only plumb's LAS check and decode: a pair with a run that was
        # never started (no log) prints nothing; a run that failed has a log but no row.
        logs = os.path.dirname(os.path.abspath(path))
        started = lambda lab: os.path.exists(os.path.join(logs, "log." + lab.replace(" ", "_").replace("/", "_") + ".err"))
        if not (started(a) and started(b)):
            return
        if a in rows and b in rows and rows[a][key] and rows[b][key]:
            print(f"  {what}: {rows[a][key] / rows[b][key]:.2f}x")
        else:
            print(f"  {what}: not measured (a run failed; see its log)")

    print("ratios (lower is better for plumb):")
    for size in sorted({lab.split()[-1] for lab in rows if lab.startswith("plumb check las")}):
        ratio(f"plumb check las {size}", f"open3d readvoxel las {size}", f"check LAS / Open3D read+voxel ({size})")
        ratio(f"plumb check las {size}", f"plumb decode las {size}", f"check LAS / plumb decode LAS ({size})")
        ratio(f"plumb check laz {size}", f"plumb decode laz {size}", f"check LAZ / plumb decode LAZ ({size})")
        if f"plumb check las {size}" in rows:
            print(f"  peak RSS check LAS ({size}): {rows[f'plumb check las {size}']['rss']:.0f} MiB")
    for lab in [l for l in rows if l.startswith("plumb check site")]:
        size = lab.split()[-1]
        ratio(lab, f"open3d readvoxel site {size}", f"check site / Open3D read+voxel ({size}; <= 0.7 wanted)")
        print(f"  peak RSS check site ({size}): {rows[lab]['rss']:.0f} MiB (<= 1024 wanted)")
    ratio("cloudcompare sor", "plumb sor", "CloudCompare SOR / plumb SOR (wall, both include the read; >= 3 wanted)")
    ratio("open3d sor", "plumb sor", "Open3D SOR / plumb SOR (stage time)", key="stage")
    # plumb's figure is the registration `check` runs (pose search, settling, fine ICP), which
    # finds the 2 deg / 25 cm offset with no initial pose; Open3D's refines from identity.
    ratio("open3d icp", "plumb icp", "Open3D ICP from identity / plumb check's registration (stage time)", key="stage")
    sizes = sorted(
        (int(lab.split()[-1]), r["wall"]) for lab, r in rows.items() if lab.startswith("plumb check las")
    )
    if len(sizes) > 1:
        (n0, t0), (n1, t1) = sizes[0], sizes[-1]
        print(f"  scaling {n0:,} -> {n1:,} points: time x{t1 / t0:.2f} for points x{n1 / n0:.2f}")


if __name__ == "__main__":
    cmd, args = sys.argv[1], sys.argv[2:]
    {"readvoxel": readvoxel, "sor": sor, "icp": icp, "summary": summary}[cmd](*args)

#!/usr/bin/env python3
"""The general-purpose alternative to sartor's scan pipeline, for the benchmark's
ratio: Open3D's statistical outlier removal, normal estimation (oriented away
from the body's vertical axis, as for any standing subject) and screened Poisson
surface reconstruction, on the same PLY scan that bench_scan times.

    OMP_NUM_THREADS=1 python3 tests/bench/open3d_baseline.py SCAN.ply [--runs 3] [--depth 9]

Uses Debian's python3-open3d (it installs for the system python3). Reading the
file is not timed. Prints a short summary on stderr and one JSON line on stdout.
"""
import argparse
import json
import resource
import statistics
import sys
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scan", help="point cloud (PLY)")
    ap.add_argument("--runs", type=int, default=3, help="timed runs (the median is reported)")
    ap.add_argument("--depth", type=int, default=9, help="Poisson octree depth")
    ap.add_argument("--neighbours", type=int, default=20, help="statistical outlier removal: neighbours")
    ap.add_argument("--std-ratio", type=float, default=2.0, help="statistical outlier removal: std ratio")
    args = ap.parse_args()

    try:
        import numpy as np
        import open3d as o3d
    except ImportError as e:
        print(f"open3d_baseline: {e}; install Debian's python3-open3d", file=sys.stderr)
        return 1
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)

    cloud = o3d.io.read_point_cloud(args.scan)
    if len(cloud.points) == 0:
        print(f"open3d_baseline: {args.scan}: no points read", file=sys.stderr)
        return 1

    sor, normals, poisson, total, cpu = [], [], [], [], []
    kept = vertices = triangles = 0
    for _ in range(max(1, args.runs)):
        c0 = time.process_time()
        t0 = time.perf_counter()
        clean, _ = cloud.remove_statistical_outlier(nb_neighbors=args.neighbours, std_ratio=args.std_ratio)
        t1 = time.perf_counter()
        clean.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=20.0, max_nn=30))
        # Poisson needs consistently oriented normals: outward from the vertical
        # line through the centroid (the scan is in millimetres, z up).
        pts = np.asarray(clean.points)
        nrm = np.asarray(clean.normals)
        outward = pts - pts.mean(axis=0)
        outward[:, 2] = 0
        flip = np.einsum("ij,ij->i", nrm, outward) < 0
        nrm[flip] *= -1
        clean.normals = o3d.utility.Vector3dVector(nrm)
        t2 = time.perf_counter()
        mesh, _ = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(clean, depth=args.depth)
        t3 = time.perf_counter()
        sor.append(t1 - t0)
        normals.append(t2 - t1)
        poisson.append(t3 - t2)
        total.append(t3 - t0)
        cpu.append(time.process_time() - c0)
        kept, vertices, triangles = len(clean.points), len(mesh.vertices), len(mesh.triangles)

    out = {
        "open3d_version": o3d.__version__,
        "points_in": len(cloud.points),
        "points_kept": kept,
        "vertices": vertices,
        "triangles": triangles,
        "poisson_depth": args.depth,
        "runs": len(total),
        "median_sor_s": statistics.median(sor),
        "median_normals_s": statistics.median(normals),
        "median_poisson_s": statistics.median(poisson),
        "median_total_s": statistics.median(total),
        "median_total_cpu_s": statistics.median(cpu),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    print(f"open3d {out['open3d_version']}: {out['points_in']} points, {kept} kept, mesh of {vertices} "
          f"vertices; median {out['median_total_s']:.2f} s wall, "
          f"{out['median_total_cpu_s']:.2f} s CPU", file=sys.stderr)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

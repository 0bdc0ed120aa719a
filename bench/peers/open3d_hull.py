# Peer of our visual hull: Open3D's VoxelGrid.carve_silhouette on the masks
# and pinhole cameras that `peers_bench inputs DIR` wrote, one run per voxel
# size in DIR/inputs.json. Writes DIR/open3d.json (median time of the runs) and
# DIR/open3d_idx_<N>mm.i32 (grid indices of the surviving voxels).
# Usage: taskset -c 0 python3 bench/peers/open3d_hull.py DIR [RUNS]
import json
import statistics
import sys
import time

import numpy as np
import open3d as o3d

out = sys.argv[1]
runs = int(sys.argv[2]) if len(sys.argv) > 2 else 3
meta = json.load(open(f"{out}/inputs.json"))

# Inputs are loaded once, outside the timed region: masks as float images
# (Open3D reads them with FloatValueAt: > 0 is foreground).
cams = []
for c in meta["cameras"]:
    mask = np.fromfile(f"{out}/{c['mask']}", np.uint8).reshape(c["height"], c["width"])
    params = o3d.camera.PinholeCameraParameters()
    intr = o3d.camera.PinholeCameraIntrinsic()
    intr.width, intr.height = c["width"], c["height"]
    intr.intrinsic_matrix = np.array(c["K"])
    params.intrinsic = intr
    ext = np.eye(4)
    ext[:3, :3] = np.array(c["R"])
    ext[:3, 3] = np.array(c["t"])
    params.extrinsic = ext
    cams.append((o3d.geometry.Image((mask > 127).astype(np.float32)), params))

results = []
for h in meta["hulls"]:
    lat = h["lattice"]
    v, dims, origin = lat["voxel"], lat["dims"], lat["origin"]
    times, dense = [], []
    for _ in range(runs):
        start = time.perf_counter()
        # The dense grid is part of the method: carving only removes voxels.
        grid = o3d.geometry.VoxelGrid.create_dense(
            origin=origin, color=[0.5, 0.5, 0.5], voxel_size=v,
            width=dims[0] * v, height=dims[1] * v, depth=dims[2] * v)
        dense.append((time.perf_counter() - start) * 1000)
        # Cameras that do not see a voxel do not carve it, as in our hull.
        for image, params in cams:
            grid.carve_silhouette(image, params, keep_voxels_outside_image=True)
        times.append((time.perf_counter() - start) * 1000)
    # The lattice must be the one our side used (Open3D rounds the extents).
    full = o3d.geometry.VoxelGrid.create_dense(
        origin=origin, color=[0.5, 0.5, 0.5], voxel_size=v,
        width=dims[0] * v, height=dims[1] * v, depth=dims[2] * v)
    assert np.allclose(full.get_max_bound() - full.get_min_bound(), np.array(dims) * v), \
        "Open3D's dense grid is not the lattice of inputs.json"
    del full
    idx = np.array([vx.grid_index for vx in grid.get_voxels()], np.int32).reshape(-1, 3)
    idx.tofile(f"{out}/open3d_idx_{lat['voxel_mm']}mm.i32")
    results.append({"voxel_mm": lat["voxel_mm"], "ms": statistics.median(times),
                    "runs_ms": times, "dense_ms": statistics.median(dense),
                    "voxels": len(idx)})
    print(f"open3d: {lat['voxel_mm']} mm: {statistics.median(times):.0f} ms, "
          f"{len(idx)} voxels kept", file=sys.stderr)
json.dump({"open3d": o3d.__version__, "hulls": results}, open(f"{out}/open3d.json", "w"))

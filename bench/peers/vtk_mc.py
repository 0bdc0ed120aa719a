# Peers of our marching cubes: VTK's vtkFlyingEdges3D and vtkMarchingCubes on
# the signed-distance volumes that `peers_bench inputs DIR` wrote (float32,
# x fastest, iso 0). Normals, gradients and scalars off, as ours runs without
# normals. One untimed warm-up run, then RUNS timed. Writes DIR/vtk.json
# (median time of the runs) and each surface as
# DIR/vtk_<filter>_<N>mm.{pts.f32,tris.i32}.
# Usage: taskset -c 0 python3 bench/peers/vtk_mc.py DIR [RUNS]
import json
import statistics
import sys
import time

import numpy as np
import vtk
from vtk.util import numpy_support

out = sys.argv[1]
runs = int(sys.argv[2]) if len(sys.argv) > 2 else 7
meta = json.load(open(f"{out}/inputs.json"))
# One thread: VTK's SMP backend (TBB in Debian) would otherwise use both cores.
vtk.vtkSMPTools.Initialize(1)

results = []
for v in meta["volumes"]:
    lat = v["lattice"]
    dims, h = lat["dims"], lat["voxel"]
    values = np.fromfile(f"{out}/{v['file']}", np.float32)
    image = vtk.vtkImageData()
    image.SetDimensions(*dims)
    image.SetSpacing(h, h, h)
    image.SetOrigin(*[o + h / 2 for o in lat["origin"]])  # the voxel centres
    image.GetPointData().SetScalars(numpy_support.numpy_to_vtk(values, deep=1))
    for name, cls in (("flying_edges", vtk.vtkFlyingEdges3D),
                      ("marching_cubes", vtk.vtkMarchingCubes)):
        f = cls()
        f.SetInputData(image)
        f.SetValue(0, 0.0)
        f.ComputeNormalsOff()
        f.ComputeGradientsOff()
        f.ComputeScalarsOff()
        f.Update()  # warm-up, untimed: first allocations, as on our side
        times = []
        for _ in range(runs):
            f.Modified()  # force a fresh execution
            start = time.perf_counter()
            f.Update()
            times.append((time.perf_counter() - start) * 1000)
        poly = f.GetOutput()
        pts = numpy_support.vtk_to_numpy(poly.GetPoints().GetData()).astype(np.float32)
        tris = numpy_support.vtk_to_numpy(poly.GetPolys().GetConnectivityArray())
        stem = f"{out}/vtk_{name}_{lat['voxel_mm']}mm"
        pts.tofile(f"{stem}.pts.f32")
        tris.astype(np.int32).tofile(f"{stem}.tris.i32")
        results.append({"voxel_mm": lat["voxel_mm"], "filter": name,
                        "ms": statistics.median(times), "runs_ms": times,
                        "triangles": poly.GetNumberOfPolys()})
        print(f"vtk: {name} {lat['voxel_mm']} mm: {statistics.median(times):.1f} ms, "
              f"{poly.GetNumberOfPolys()} triangles", file=sys.stderr)
json.dump({"vtk": vtk.vtkVersion.GetVTKVersion(), "volumes": results},
          open(f"{out}/vtk.json", "w"))

# The hull module: octree visual hull with sub-voxel surface crossings, and the
# analytic capsule scenes its tests and benchmarks use.
studio4d_add_library(NAME hull
  SRCS silhouette.cc visual_hull.cc
  PUBLIC_DEPS studio4d::core studio4d::mesh opencv_core
  PRIVATE_DEPS opencv_imgproc
)
studio4d_add_library(NAME hull_scenes
  SRCS scene.cc
  PUBLIC_DEPS studio4d::hull studio4d::core opencv_core
)

studio4d_add_test(hull silhouette_test DEPS studio4d::hull_scenes studio4d::hull)
studio4d_add_test(hull visual_hull_test DEPS studio4d::hull_scenes studio4d::hull)

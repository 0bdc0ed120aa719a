# The hull module: octree visual hull with sub-voxel surface crossings, and the
# analytic capsule scenes its tests and benchmarks use.
studio4d_add_library(NAME hull
  SRCS silhouette.cc smooth.cc visual_hull.cc
  PUBLIC_DEPS studio4d::core studio4d::mesh opencv_core
  PRIVATE_DEPS TBB::tbb
)
studio4d_add_library(NAME hull_scenes
  SRCS scene.cc
  PUBLIC_DEPS studio4d::hull studio4d::core opencv_core
)

studio4d_add_test(hull silhouette_test DEPS studio4d::hull_scenes studio4d::hull)
studio4d_add_test(hull visual_hull_test DEPS studio4d::hull_scenes studio4d::hull studio4d::eval)

# The lattice projection is branch-free float code; GCC if-converts (and so
# vectorises) float comparisons only when it may assume they do not trap.
# studio4d never enables floating-point exceptions, so results are unchanged.
# No contraction into fused multiply-adds: the AVX-512 clone has them, the
# others do not, and every clone (and the scalar point test) must round alike.
set_source_files_properties(silhouette.cc PROPERTIES COMPILE_OPTIONS
  "-fno-trapping-math;-ffp-contract=off")
studio4d_add_test(hull synth_hull_test DEPS studio4d::hull studio4d::synth studio4d::eval)
studio4d_add_test(hull smooth_test DEPS studio4d::hull studio4d::synth studio4d::eval)

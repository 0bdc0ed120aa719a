# Texturing: visibility against the rasterizer's depth, graph-cut view
# selection (alpha-expansion on Boykov-Kolmogorov max-flow, libmaxflow),
# seam levelling, atlas assembly, per-vertex colours.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MAXFLOW REQUIRED IMPORTED_TARGET GLOBAL maxflow)

studio4d_add_library(NAME texture
  SRCS atlas.cc labeling.cc seam_leveling.cc texturer.cc
  PUBLIC_DEPS studio4d::core studio4d::mesh opencv_core
  PRIVATE_DEPS studio4d::render opencv_imgproc PkgConfig::MAXFLOW TBB::tbb
)
# The per-vertex facing loop takes square roots; without errno handling GCC
# vectorises it (no argument is negative). Its clones round as the scalar
# code does only without fused multiply-adds.
target_compile_options(studio4d_texture PRIVATE -fno-math-errno -ffp-contract=off)

studio4d_add_test(texture labeling_test DEPS studio4d::texture)
studio4d_add_test(texture atlas_test DEPS studio4d::texture)
studio4d_add_test(texture texturer_test DEPS studio4d::texture studio4d::render studio4d::synth studio4d::eval studio4d::hull)
studio4d_add_test(texture real_dino_test DEPS studio4d::texture studio4d::eval studio4d::hull)
studio4d_add_test(texture temporal_test DEPS studio4d::texture studio4d::render studio4d::synth studio4d::hull)

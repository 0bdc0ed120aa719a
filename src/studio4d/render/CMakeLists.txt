studio4d_add_library(NAME render
  SRCS rasterizer.cc
  PUBLIC_DEPS studio4d::core studio4d::mesh opencv_core
  PRIVATE_DEPS TBB::tbb
)
# The vertex projection's vector clones round as the scalar code does only
# without fused multiply-adds.
target_compile_options(studio4d_render PRIVATE -ffp-contract=off)
studio4d_add_test(render rasterizer_test DEPS studio4d::render)

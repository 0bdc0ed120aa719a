studio4d_add_library(NAME render
  SRCS rasterizer.cc
  PUBLIC_DEPS studio4d::core studio4d::mesh opencv_core
  PRIVATE_DEPS TBB::tbb
)
studio4d_add_test(render rasterizer_test DEPS studio4d::render)

studio4d_add_library(NAME mesh
  SRCS mesh.cc
  PUBLIC_DEPS studio4d::core opencv_core
)

studio4d_add_library(NAME synth
  SRCS actor.cc studio.cc
  PUBLIC_DEPS studio4d::core studio4d::mesh studio4d::render studio4d::capture opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_imgcodecs TBB::tbb nlohmann_json::nlohmann_json
)
studio4d_add_test(synth actor_test DEPS studio4d::synth)
studio4d_add_test(synth studio_test DEPS studio4d::synth opencv_calib3d opencv_imgproc)

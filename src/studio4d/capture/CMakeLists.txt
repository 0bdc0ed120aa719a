studio4d_add_library(NAME capture
  SRCS capture.cc frame_source.cc make_capture.cc
  PUBLIC_DEPS studio4d::core opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_imgcodecs opencv_videoio nlohmann_json::nlohmann_json TBB::tbb
)
studio4d_add_test(capture capture_test DEPS studio4d::capture opencv_imgcodecs)
studio4d_add_test(capture make_capture_test DEPS studio4d::capture opencv_imgcodecs)
studio4d_add_test(capture video_source_test DEPS studio4d::capture opencv_imgcodecs)

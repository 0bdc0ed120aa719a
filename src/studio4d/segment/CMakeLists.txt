# Segmentation: per-camera background model and foreground masks (PAPER.md
# section 3.2: spherical colour difference, robust outlier threshold, disc
# morphology), with a plain RGB threshold and OpenCV's MOG2 behind the same
# interface for comparison.
studio4d_add_library(NAME segment
  SRCS
    background_model.cc
    key_colour.cc
    mask_metrics.cc
    morphology.cc
    photometric.cc
    frame_segmenter.cc
    segment_capture.cc
    segmenter.cc
    spherical.cc
  PUBLIC_DEPS studio4d::core studio4d::capture opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_video TBB::tbb spdlog::spdlog
)
# The spherical kernels use std::sqrt in plain loops; without errno handling
# GCC can vectorise them (no effect on results: no argument is negative).
target_compile_options(studio4d_segment PRIVATE -fno-math-errno)

studio4d_add_test(segment background_model_test DEPS studio4d::segment)
studio4d_add_test(segment spherical_test DEPS studio4d::segment opencv_imgproc)
studio4d_add_test(segment morphology_test DEPS studio4d::segment opencv_imgproc)
studio4d_add_test(segment key_colour_test DEPS studio4d::segment opencv_imgproc)
studio4d_add_test(segment photometric_test DEPS studio4d::segment)
studio4d_add_test(segment segmenter_test DEPS studio4d::segment opencv_imgproc)
studio4d_add_test(segment frame_segmenter_test DEPS studio4d::segment opencv_imgproc TBB::tbb)
studio4d_add_test(segment segment_capture_test DEPS studio4d::segment studio4d::capture)
studio4d_add_test(segment synth_quality_test DEPS studio4d::segment studio4d::synth)

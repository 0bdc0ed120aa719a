# calib: chessboard detection, per-camera intrinsics (Zhang 2000), multi-camera
# bundle adjustment (Ceres), world frame, exports.
studio4d_add_library(NAME calib
  SRCS chessboard.cc bundle.cc intrinsics.cc calibrate.cc export.cc
  PUBLIC_DEPS studio4d::core studio4d::capture opencv_core
  PRIVATE_DEPS opencv_calib3d opencv_imgproc opencv_imgcodecs Ceres::ceres TBB::tbb
)

studio4d_add_test(calib chessboard_test DEPS studio4d::calib opencv_imgproc)
studio4d_add_test(calib intrinsics_test DEPS studio4d::calib opencv_imgproc)
studio4d_add_test(calib calibrate_test DEPS studio4d::calib opencv_imgcodecs opencv_imgproc)
studio4d_add_test(calib export_test DEPS studio4d::calib opencv_imgproc)
studio4d_add_test(calib real_images_test DEPS studio4d::calib opencv_calib3d opencv_imgcodecs opencv_imgproc)
studio4d_add_test(calib synth_test DEPS studio4d::calib studio4d::synth)
studio4d_add_test(calib bayer_test DEPS studio4d::calib studio4d::synth studio4d::eval)

# Quality figures against ground truth: surface distances, calibration error,
# image PSNR/SSIM and the leave-one-out texture protocol.
studio4d_add_library(NAME eval
  SRCS image_metrics.cc mesh_distance.cc rig_error.cc silhouette_iou.cc
  PUBLIC_DEPS studio4d::core studio4d::mesh studio4d::texture opencv_core
  PRIVATE_DEPS studio4d::render opencv_imgproc TBB::tbb
)
studio4d_add_test(eval mesh_distance_test DEPS studio4d::eval)
studio4d_add_test(eval rig_error_test DEPS studio4d::eval)
studio4d_add_test(eval image_metrics_test DEPS studio4d::eval opencv_imgproc)

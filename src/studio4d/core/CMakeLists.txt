# ISA-L: the PNG fast path's inflate and CRC-32 (png_decode.cc).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBISAL REQUIRED IMPORTED_TARGET GLOBAL libisal)

studio4d_add_library(NAME core
  SRCS camera.cc error.cc file_io.cc fingerprint.cc logging.cc memory.cc rig.cc rig_formats.cc
    png_decode.cc shrink.cc
  PUBLIC_DEPS Eigen3::Eigen fmt::fmt spdlog::spdlog
  PRIVATE_DEPS opencv_core opencv_imgcodecs opencv_imgproc PNG::PNG PkgConfig::LIBISAL
    nlohmann_json::nlohmann_json
)
target_include_directories(studio4d_core PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(studio4d_core PUBLIC STUDIO4D_VERSION="${PROJECT_VERSION}")

studio4d_add_test(core camera_test DEPS studio4d::core opencv_calib3d)
studio4d_add_test(core rig_test DEPS studio4d::core opencv_core)
studio4d_add_test(core rig_formats_test DEPS studio4d::core opencv_core)
studio4d_add_test(core file_io_test DEPS studio4d::core opencv_core opencv_imgcodecs ZLIB::ZLIB)
studio4d_add_test(core png_decode_test
  DEPS studio4d::core opencv_core opencv_imgcodecs PNG::PNG ZLIB::ZLIB)
studio4d_add_test(core fingerprint_test DEPS studio4d::core)
studio4d_add_test(core memory_test DEPS studio4d::core)
studio4d_add_test(core shrink_test DEPS studio4d::core opencv_core opencv_imgproc)

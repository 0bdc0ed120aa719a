# Acquisition: raw recording (writer, ring, index, recorder), extraction to a
# capture folder (sync, debayer, white balance), the LED schedule, and the
# thin GigE Vision layer (Aravis, PRIVATE: only aravis_camera.cc includes it).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)

studio4d_add_library(NAME acquire
  SRCS rig_config.cc raw_format.cc frame_ring.cc recorder.cc sync.cc extract.cc
       led_schedule.cc aravis_camera.cc
  PUBLIC_DEPS studio4d::core
  PRIVATE_DEPS studio4d::capture opencv_core opencv_imgproc TBB::tbb nlohmann_json::nlohmann_json
               PkgConfig::ARAVIS Threads::Threads
)
studio4d_add_test(acquire rig_config_test DEPS studio4d::acquire)
studio4d_add_test(acquire raw_format_test DEPS studio4d::acquire)
studio4d_add_test(acquire recorder_test DEPS studio4d::acquire)
studio4d_add_test(acquire sync_test DEPS studio4d::acquire)
studio4d_add_test(acquire extract_test DEPS studio4d::acquire studio4d::capture opencv_imgproc)
studio4d_add_test(acquire led_schedule_test DEPS studio4d::acquire studio4d::synth)
# Real GigE Vision: arv-fake-gv-camera-0.8 simulators in a network namespace
# (needs root; fails, never skips, without it). RUN_SERIAL: it times frames.
# It runs the studio4d binary: not in a build of some modules without cli.
if("cli" IN_LIST STUDIO4D_MODULES)
  studio4d_add_test(acquire gige_test DEPS studio4d::acquire opencv_core)
endif()
if(TARGET acquire_gige_test)
  target_compile_definitions(acquire_gige_test PRIVATE
    STUDIO4D_BINARY="$<TARGET_FILE:studio4d>")
  set_tests_properties(acquire/gige_test PROPERTIES RUN_SERIAL TRUE TIMEOUT 300)
endif()

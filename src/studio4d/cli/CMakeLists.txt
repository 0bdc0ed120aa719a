# The `studio4d` binary: one file per subcommand, table in main.cc.
add_executable(studio4d
  main.cc
  import_calib.cc
  synth.cc
  demo.cc
  calibrate.cc
  reconstruct.cc
  segment.cc
  stage_flags.cc
  texture.cc
  run.cc
  live.cc
  eval.cc
  render.cc
  view.cc
  compose.cc
  make_capture.cc
  cameras.cc
  record.cc
  extract.cc
  led_schedule.cc
)
target_compile_options(studio4d PRIVATE ${STUDIO4D_WARNINGS})
target_link_libraries(studio4d PRIVATE studio4d::core studio4d::synth studio4d::pipeline CLI11::CLI11
                      nlohmann_json::nlohmann_json)
target_link_libraries(studio4d PRIVATE studio4d::calib)
target_link_libraries(studio4d PRIVATE studio4d::hull)
target_link_libraries(studio4d PRIVATE studio4d::segment)
target_link_libraries(studio4d PRIVATE studio4d::render studio4d::view)
target_link_libraries(studio4d PRIVATE studio4d::capture)
target_link_libraries(studio4d PRIVATE studio4d::acquire)
set_target_properties(studio4d PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(STUDIO4D_BUILD_TESTS)
  add_test(NAME cli/cli_test
    COMMAND ${CMAKE_COMMAND} -E env STUDIO4D=$<TARGET_FILE:studio4d>
            SHARED_DIR=${PROJECT_SOURCE_DIR}/../shared
            bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh)
endif()

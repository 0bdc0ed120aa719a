# Orchestration of the stages: the per-frame path (FrameProcessor), the
# result folder (Workspace), the drivers over it (run, reconstruct, live,
# the demo) and their reports.
studio4d_add_library(NAME pipeline
  SRCS demo.cc evaluate.cc frame_processor.cc live.cc live_cameras.cc reconstruct.cc report.cc run.cc sequence.cc
       texture_meshes.cc
       workspace.cc
  PUBLIC_DEPS studio4d::core studio4d::capture studio4d::segment studio4d::hull
              studio4d::mesh studio4d::texture studio4d::synth studio4d::eval
              studio4d::acquire
  PRIVATE_DEPS studio4d::calib nlohmann_json::nlohmann_json TBB::tbb
)
# oneTBB 2021.8's flow graph frees a task by casting `this` to the derived
# type after running its destructor (graph_task::destruct_and_deallocate),
# which UBSan's vptr check reports in TBB's own header; live.cc is the one
# file that instantiates it. The rest of UBSan stays on there.
if(CMAKE_CXX_FLAGS_RELWITHDEBINFO MATCHES "undefined" OR CMAKE_CXX_FLAGS MATCHES "undefined")
  set_source_files_properties(live.cc PROPERTIES COMPILE_OPTIONS -fno-sanitize=vptr)
endif()
studio4d_add_test(pipeline reconstruct_test DEPS studio4d::pipeline studio4d::synth nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc)
# The real-data worked examples (docs/real-data.md): skip without ../shared.
studio4d_add_test(pipeline temple_test DEPS studio4d::pipeline)
studio4d_add_test(pipeline real_temple_test DEPS studio4d::pipeline)
studio4d_add_test(pipeline run_test DEPS studio4d::pipeline studio4d::synth nlohmann_json::nlohmann_json)
if(STUDIO4D_BUILD_TESTS)
  add_test(NAME pipeline/resume_test
    COMMAND ${CMAKE_COMMAND} -E env STUDIO4D=$<TARGET_FILE:studio4d>
            bash ${CMAKE_CURRENT_SOURCE_DIR}/resume_test.sh)
  # The faults of docs/robustness.md "studio4d run": a disk filling up (a
  # small tmpfs; skipped, exit 77, where none can be mounted), SIGKILL at
  # random points, bad takes.
  foreach(name disk_full_test kill_test faults_test)
    add_test(NAME pipeline/${name}
      COMMAND ${CMAKE_COMMAND} -E env STUDIO4D=$<TARGET_FILE:studio4d>
              bash ${CMAKE_CURRENT_SOURCE_DIR}/${name}.sh)
    set_tests_properties(pipeline/${name} PROPERTIES TIMEOUT ${STUDIO4D_TEST_TIMEOUT} SKIP_RETURN_CODE 77)
  endforeach()
endif()
studio4d_add_test(pipeline live_test DEPS studio4d::pipeline studio4d::synth)
studio4d_add_test(pipeline live_cameras_test DEPS studio4d::pipeline studio4d::acquire)

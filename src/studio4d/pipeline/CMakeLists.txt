# Orchestration of the stages: the per-frame path (FrameProcessor), the
# result folder (Workspace), the one-command run and its reports, the demo.
studio4d_add_library(NAME pipeline
  SRCS demo.cc evaluate.cc frame_processor.cc live.cc live_cameras.cc report.cc run.cc sequence.cc
       texture_meshes.cc
       workspace.cc
  PUBLIC_DEPS studio4d::core studio4d::capture studio4d::segment studio4d::hull
              studio4d::mesh studio4d::texture studio4d::synth studio4d::eval
              studio4d::acquire
  PRIVATE_DEPS studio4d::calib nlohmann_json::nlohmann_json TBB::tbb
)
studio4d_add_test(pipeline run_test DEPS studio4d::pipeline studio4d::synth nlohmann_json::nlohmann_json)
if(STUDIO4D_BUILD_TESTS)
  add_test(NAME pipeline/resume_test
    COMMAND ${CMAKE_COMMAND} -E env STUDIO4D=$<TARGET_FILE:studio4d>
            bash ${CMAKE_CURRENT_SOURCE_DIR}/resume_test.sh)
endif()
studio4d_add_test(pipeline live_test DEPS studio4d::pipeline studio4d::synth)
studio4d_add_test(pipeline live_cameras_test DEPS studio4d::pipeline studio4d::acquire)

# Google Benchmark programs, one per file; `make bench` runs them all
# (bench/run.sh). Figures go to docs/BENCHMARKS.md with date and machine.

# studio4d_add_bench(<name> DEPS ...): builds <name>.cc into build/bench/<name>.
function(studio4d_add_bench name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  # Skip benchmarks of modules left out by STUDIO4D_ONLY_MODULES.
  foreach(dep IN LISTS ARG_DEPS)
    if(dep MATCHES "^studio4d::" AND NOT TARGET ${dep})
      return()
    endif()
  endforeach()
  add_executable(${name} ${name}.cc)
  target_compile_options(${name} PRIVATE ${STUDIO4D_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()

# One line per benchmark program (keep sorted).
studio4d_add_bench(calib_bench DEPS studio4d::calib studio4d::synth opencv_calib3d opencv_imgcodecs opencv_imgproc TBB::tbb)
studio4d_add_bench(hull_bench DEPS studio4d::hull studio4d::hull_scenes studio4d::synth TBB::tbb)
studio4d_add_bench(image_io_bench DEPS studio4d::core studio4d::capture studio4d::synth
                   opencv_imgcodecs opencv_imgproc)
studio4d_add_bench(mesh_io_bench DEPS studio4d::mesh)
studio4d_add_bench(render_bench DEPS studio4d::render)
studio4d_add_bench(segment_bench DEPS studio4d::segment opencv_imgproc TBB::tbb)
studio4d_add_bench(texture_bench DEPS studio4d::texture studio4d::hull studio4d::synth opencv_imgcodecs)

# Peers side by side (bench/peers.sh): our half of a bench against OpenCV's
# MOG2, Open3D's silhouette carving and VTK's marching cubes. Not a Google
# Benchmark program, so it lives in bin/ where bench/run.sh does not run it.
if(TARGET studio4d::synth AND TARGET studio4d::hull AND TARGET studio4d::eval)
  add_executable(peers_bench peers_bench.cc)
  target_compile_options(peers_bench PRIVATE ${STUDIO4D_WARNINGS})
  target_link_libraries(peers_bench PRIVATE studio4d::synth studio4d::segment studio4d::hull
    studio4d::eval studio4d::mesh studio4d::render opencv_video TBB::tbb
    nlohmann_json::nlohmann_json fmt::fmt)
  set_target_properties(peers_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()

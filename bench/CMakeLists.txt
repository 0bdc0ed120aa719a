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
studio4d_add_bench(hull_bench DEPS studio4d::hull studio4d::hull_scenes studio4d::synth)
studio4d_add_bench(mesh_io_bench DEPS studio4d::mesh)
studio4d_add_bench(render_bench DEPS studio4d::render)
studio4d_add_bench(segment_bench DEPS studio4d::segment opencv_imgproc TBB::tbb)
studio4d_add_bench(texture_bench DEPS studio4d::texture studio4d::hull studio4d::synth opencv_imgcodecs)

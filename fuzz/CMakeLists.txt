# Fuzz targets of every reader and parser (docs/robustness.md), each as
# name:module[,helper modules]. Two builds of
# the same sources:
#  - with STUDIO4D_FUZZ (clang, the "fuzz" preset): libFuzzer binaries
#    fuzz/<name> that `make fuzz` runs for a short while on a copy of
#    corpus/<name>;
#  - otherwise: replay programs that ctest runs as fuzz/<name> over the seed
#    corpus and over regressions/<name>, every input that once crashed a
#    target.
set(STUDIO4D_FUZZ_TARGETS
  calib_json_fuzz:core
  pmatrix_fuzz:core
  opencv_yaml_fuzz:core
  rig_formats_fuzz:core
  capture_json_fuzz:capture
  mesh_fuzz:mesh
  image_fuzz:core
  raw_recording_fuzz:acquire
  recording_json_fuzz:acquire
  scene_json_fuzz:view,mesh
  sequence_json_fuzz:view,mesh
)
foreach(entry IN LISTS STUDIO4D_FUZZ_TARGETS)
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 modules)
  string(REPLACE "," ";" modules ${modules})  # the reader's module, then helpers
  list(GET modules 0 module)
  if(NOT TARGET studio4d::${module})
    continue()  # a prefix build (STUDIO4D_ONLY_MODULES) without the module
  endif()
  list(TRANSFORM modules PREPEND studio4d::)
  if(STUDIO4D_FUZZ)
    add_executable(${name} ${name}.cc)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  else()
    if(NOT STUDIO4D_BUILD_TESTS)
      continue()
    endif()
    add_executable(${name} ${name}.cc replay_main.cc)
    add_test(NAME fuzz/${name}
             COMMAND ${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                     ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  target_compile_options(${name} PRIVATE ${STUDIO4D_WARNINGS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${modules} studio4d::core opencv_core)
endforeach()

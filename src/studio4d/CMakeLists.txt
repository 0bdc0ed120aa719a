# Modules in dependency order: each may use only those listed before it, so the
# module graph stays a DAG (core at the bottom, pipeline and cli at the top).
set(STUDIO4D_MODULES
  core
  mesh
  render
  capture
  synth
  segment
  calib
  hull
  texture
  eval
  pipeline
  cli
)
foreach(module IN LISTS STUDIO4D_MODULES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

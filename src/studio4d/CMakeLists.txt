# Modules in dependency order: each may use only those listed before it, so the
# module graph stays a DAG (core at the bottom, pipeline and cli at the top).
set(STUDIO4D_MODULES
  core
  mesh
  render
  capture
  synth
  acquire
  segment
  calib
  hull
  texture
  eval
  view
  pipeline
  cli
)
# A developer may build a prefix of the graph, e.g. -DSTUDIO4D_ONLY_MODULES="core;mesh",
# while another module is half-written in the same tree. Empty: all.
set(STUDIO4D_ONLY_MODULES "" CACHE STRING "Build only these modules (default: all)")
set(STUDIO4D_ALL_MODULES ${STUDIO4D_MODULES})
if(STUDIO4D_ONLY_MODULES)
  set(STUDIO4D_MODULES ${STUDIO4D_ONLY_MODULES})
endif()
foreach(module IN LISTS STUDIO4D_MODULES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

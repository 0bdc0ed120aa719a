# The mesh module: the Mesh type, its file formats (PLY, OBJ+MTL, GLB) and
# cleanup (small components, Taubin smoothing, decimation, welding).

# GLOBAL: the static library's private link dependencies surface in every
# program that links it, from any folder, so the imported targets must be
# visible there too.
find_package(TinyGLTF REQUIRED GLOBAL)
find_package(meshoptimizer REQUIRED GLOBAL)

studio4d_add_library(NAME mesh
  SRCS mesh.cc cleanup.cc gltf.cc mesh_io.cc obj.cc ply.cc marching_cubes.cc topology.cc
  PUBLIC_DEPS studio4d::core opencv_core
  PRIVATE_DEPS opencv_imgcodecs opencv_imgproc nlohmann_json::nlohmann_json
               TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer TBB::tbb
)

studio4d_add_test(mesh cleanup_test DEPS studio4d::mesh)
studio4d_add_test(mesh mesh_io_test DEPS studio4d::mesh)
studio4d_add_test(mesh ply_test DEPS studio4d::mesh)
studio4d_add_test(mesh obj_test DEPS studio4d::mesh)
studio4d_add_test(mesh gltf_test DEPS studio4d::mesh TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
studio4d_add_test(mesh topology_test DEPS studio4d::mesh)
studio4d_add_test(mesh marching_cubes_test DEPS studio4d::mesh)

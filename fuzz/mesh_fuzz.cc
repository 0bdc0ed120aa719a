// The mesh readers on arbitrary bytes: PLY (ASCII and binary), OBJ, and
// glTF (binary .glb and JSON .gltf). Each mesh read must pass Mesh::Check.
#include "fuzz/fuzz_util.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/mesh/obj.h"
#include "studio4d/mesh/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace studio4d;
  // The first byte picks the reader so that one corpus serves all four.
  if (size == 0) return 0;
  const int which = data[0] % 4;
  ++data;
  --size;
  static const char* const kNames[] = {"m.ply", "m.obj", "m.glb", "m.gltf"};
  const auto path = fuzz::WriteInput(kNames[which], data, size);
  return fuzz::Expect([&] {
    mesh::Mesh m;
    if (which == 0) m = mesh::ReadPly(path);
    if (which == 1) m = mesh::ReadObj(path);
    if (which >= 2) m = mesh::ReadGltf(path);
    m.Check();
  });
}

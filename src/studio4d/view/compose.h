// `studio4d compose`: a mixed-reality scene file (the viewer's scene.json,
// docs/viewer.md) exported as one GLB for other tools — one moment of the
// scene, or the whole scene as an animated glTF with one node per time step,
// each shown in turn (a STEP animation of the nodes' scale).
//
// The frames' meshes are copied from their GLBs as they are (studio
// coordinates, as studio4d writes them; textures and colours kept), placed
// by each instance's transform under one node that turns the studio's Z up
// into glTF's Y up. A mesh used by several instances or steps is stored once.
#pragma once

#include <filesystem>
#include <string>

namespace studio4d::view {

// Scene time advances in steps of 1/kSceneFps seconds, as in the viewer.
inline constexpr double kSceneFps = 25.0;

struct ComposeOptions {
  std::filesystem::path scene_path;  // scene.json
  std::filesystem::path out_path;    // .glb to write (atomically)
  // The scene step to export when not animated (default 0: t = 0 s).
  int frame = 0;
  // Export every step of the scene's duration as an animation (default false).
  bool animated = false;
  // InputError naming the bad field.
  void Check() const;
};

struct ComposeReport {
  int steps = 0;      // time steps written (1 unless animated)
  int instances = 0;  // instances in the scene
  int meshes = 0;     // distinct frame meshes stored
  size_t bytes = 0;   // size of the written file
};

// Reads the scene and its sequences and writes the GLB. InputError naming
// the file and field for a bad scene, a missing sequence or frame file.
ComposeReport Compose(const ComposeOptions& options);

}  // namespace studio4d::view

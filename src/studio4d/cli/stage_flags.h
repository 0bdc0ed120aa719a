// Each stage's command-line flags, declared once and shared by the commands
// that run the stage (reconstruct, texture, run, demo), so a flag means the
// same everywhere and its range is checked in one place (the options'
// Check()).
#pragma once

#include <string>

#include "studio4d/pipeline/frame_processor.h"

namespace CLI {
class App;
}

namespace studio4d::cli {

// --voxel, --bbox, --max-missing, --min-views. `bbox` receives the text of
// --bbox (ApplyHullFlags parses it).
void AddHullFlags(CLI::App& app, hull::HullOptions* options, std::string* bbox);
void ApplyHullFlags(const std::string& bbox, hull::HullOptions* options);

// --min-component, --smooth, --decimate.
void AddCleanupFlags(CLI::App& app, pipeline::CleanupOptions* options);

// --atlas, --smoothness, --no-leveling, --temporal, --edge-margin.
void AddTextureFlags(CLI::App& app, texture::TextureOptions* options);

}  // namespace studio4d::cli

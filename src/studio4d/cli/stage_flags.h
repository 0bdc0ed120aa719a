// Each stage's command-line flags, declared once and shared by the commands
// that run the stage (segment, reconstruct, texture, run, live), so a flag
// means the same everywhere and its range is checked in one place (the
// options' Check(), or Apply*Flags for what only a command line can get
// wrong).
#pragma once

#include <string>

#include "studio4d/pipeline/frame_processor.h"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace studio4d::cli {

// --method, --key and each method's settings (--k, --rgb-threshold, ...),
// the morphology's radii. `text` receives what ApplySegmentFlags parses.
struct SegmentFlagText {
  std::string method = "spherical";
  std::string key = "green";
};
void AddSegmentFlags(CLI::App& app, segment::SegmentOptions* options,
                     SegmentFlagText* text);
void ApplySegmentFlags(const SegmentFlagText& text, segment::SegmentOptions* options);

// --voxel, --bbox, --max-missing, --min-views. `bbox` receives the text of
// --bbox (ApplyHullFlags parses it). With `chosen_from_rig`, the command
// picks --voxel and --min-views from the box and the rig when they are not
// given (the help says so; the returned options tell whether they were).
struct HullFlags {
  CLI::Option* voxel = nullptr;
  CLI::Option* min_views = nullptr;
};
HullFlags AddHullFlags(CLI::App& app, hull::HullOptions* options, std::string* bbox,
                       bool chosen_from_rig = false);
void ApplyHullFlags(const std::string& bbox, hull::HullOptions* options);

// --min-component, --smooth, --decimate.
void AddCleanupFlags(CLI::App& app, pipeline::CleanupOptions* options);

// --atlas, --smoothness, --no-leveling, --temporal, --edge-margin.
void AddTextureFlags(CLI::App& app, texture::TextureOptions* options);

}  // namespace studio4d::cli

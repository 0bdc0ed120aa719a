// Builds a capture folder from one image per camera (see make_capture.h).
#include "studio4d/capture/make_capture.h"

#include <algorithm>
#include <random>

#include <fmt/args.h>
#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/rig.h"

namespace fs = std::filesystem;

namespace studio4d::capture {
namespace {

bool IsImageName(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  for (const char* e :
       {".png", ".jpg", ".jpeg", ".ppm", ".pgm", ".pnm", ".bmp", ".tif", ".tiff"}) {
    if (ext == e) return true;
  }
  return false;
}

// The file of camera `index` in `dir`: by pattern, or the image whose stem is
// the camera's name. InputError naming the camera and what was looked for.
fs::path FindFile(const fs::path& dir, const std::string& pattern,
                  const std::string& camera, int index, const char* what,
                  const char* flag) {
  if (!pattern.empty()) {
    std::string name;
    try {
      name = fmt::format(fmt::runtime(pattern), fmt::arg("camera", camera),
                         fmt::arg("index", index), fmt::arg("index1", index + 1));
    } catch (const fmt::format_error& e) {
      ThrowInputError(
          "{} '{}' is not a valid pattern ({}); use {{camera}}, {{index}} or {{index1}}, "
          "e.g. 'mask_{{index:03d}}.png'",
          flag, pattern, e.what());
    }
    const fs::path p = dir / name;
    if (!fs::exists(p)) {
      ThrowInputError("camera '{}': {} {} not found ({} '{}')", camera, what, p.string(),
                      flag, pattern);
    }
    return p;
  }
  std::vector<fs::path> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_regular_file() && IsImageName(entry.path()) &&
        entry.path().stem() == camera) {
      found.push_back(entry.path());
    }
  }
  if (ec) ThrowInputError("{}: cannot list folder: {}", dir.string(), ec.message());
  if (found.empty()) {
    ThrowInputError(
        "camera '{}': no {} named '{}.<png|jpg|ppm|...>' in {}; name the files with {} "
        "(e.g. '{{camera}}_mask.png' or 'mask_{{index:03d}}.png')",
        camera, what, camera, dir.string(), flag);
  }
  if (found.size() > 1) {
    ThrowInputError("camera '{}': several {}s in {} ({} and {}); choose with {}", camera,
                    what, dir.string(), found[0].filename().string(),
                    found[1].filename().string(), flag);
  }
  return found[0];
}

// What a previous MakeCapture wrote, and nothing else: safe to replace.
bool IsMadeCapture(const fs::path& dir) {
  if (!fs::exists(dir / "capture.json")) return false;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name != "capture.json" && name != "frames" && name != "masks") return false;
  }
  return true;
}

}  // namespace

MakeCaptureReport MakeCapture(const MakeCaptureOptions& options) {
  if (!fs::is_directory(options.images_dir)) {
    ThrowInputError("{}: images folder not found", options.images_dir.string());
  }
  const bool with_masks = !options.masks_dir.empty();
  if (with_masks && !fs::is_directory(options.masks_dir)) {
    ThrowInputError("{}: masks folder not found", options.masks_dir.string());
  }
  if (!(options.fps > 0)) ThrowInputError("--fps must be > 0, got {}", options.fps);
  const core::Rig rig = core::ReadCalibJson(options.calib_path);
  const fs::path out = options.out_dir.lexically_normal();
  if (out.empty() || out.filename().empty()) {
    ThrowInputError("--out must name a folder, got '{}'", options.out_dir.string());
  }
  if (fs::exists(out) && !fs::is_empty(out) && !IsMadeCapture(out)) {
    ThrowInputError(
        "{} exists and is not a capture made by make-capture (it holds more than "
        "capture.json, frames/ and masks/); choose another --out",
        out.string());
  }

  // Everything is found and checked before anything is written.
  struct Entry {
    fs::path image, mask;
  };
  std::vector<Entry> entries;
  for (int i = 0; i < rig.size(); ++i) {
    const core::Camera& camera = rig.cameras[i];
    Entry e;
    e.image = FindFile(options.images_dir, options.image_pattern, camera.name, i, "image",
                       "--image-pattern");
    const cv::Mat image = core::ReadColorImage(e.image);
    if (image.cols != camera.width || image.rows != camera.height) {
      ThrowInputError(
          "camera '{}': image {} is {}x{} but the calibration says {}x{}; the images "
          "must be the calibrated ones (not resized or cropped)",
          camera.name, e.image.string(), image.cols, image.rows, camera.width,
          camera.height);
    }
    if (with_masks) {
      e.mask = FindFile(options.masks_dir, options.mask_pattern, camera.name, i, "mask",
                        "--mask-pattern");
    }
    entries.push_back(e);
  }

  // Build beside the destination, then swap it in.
  std::random_device rd;
  const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
  fs::create_directories(parent);
  const fs::path staging =
      parent / fmt::format(".{}.partial-{:08x}", out.filename().string(), rd());
  MakeCaptureReport report;
  report.masks = with_masks;
  try {
    for (int i = 0; i < rig.size(); ++i) {
      const std::string& name = rig.cameras[i].name;
      report.cameras.push_back(name);
      const Entry& e = entries[i];
      std::string ext = e.image.extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
      const fs::path frame = staging / "frames" / name / ("000000" + ext);
      fs::create_directories(frame.parent_path());
      if (options.copy) {
        fs::copy_file(e.image, frame);
      } else {
        fs::create_symlink(fs::absolute(e.image).lexically_normal(), frame);
      }
      if (with_masks) {
        cv::Mat mask;
        try {
          mask = core::ReadImageAsGray(e.mask);
        } catch (const InputError& err) {
          ThrowInputError("camera '{}': mask: {}", name, err.what());
        }
        if (mask.cols != rig.cameras[i].width || mask.rows != rig.cameras[i].height) {
          ThrowInputError("camera '{}': mask {} is {}x{} but its image is {}x{}", name,
                          e.mask.string(), mask.cols, mask.rows, rig.cameras[i].width,
                          rig.cameras[i].height);
        }
        // Masks from elsewhere come as 0/1, 0/255 or anti-aliased grey.
        const double max = *std::max_element(mask.begin<uint8_t>(), mask.end<uint8_t>());
        cv::threshold(mask, mask, max <= 1 ? 0 : 127, 255, cv::THRESH_BINARY);
        core::WriteImage(staging / "masks" / name / "000000.png", mask);
      }
    }
    WriteCaptureJson(staging, report.cameras, options.fps, BoardSpec{});
    if (fs::exists(out)) fs::remove_all(out);
    fs::rename(staging, out);
  } catch (const fs::filesystem_error& e) {
    std::error_code ec;
    fs::remove_all(staging, ec);
    ThrowInputError("{}: cannot write the capture: {}", out.string(), e.what());
  } catch (...) {
    std::error_code ec;
    fs::remove_all(staging, ec);
    throw;
  }
  spdlog::info("{}: {} cameras, 1 frame{}{}", out.string(), rig.size(),
               with_masks ? ", masks" : "", options.copy ? " (images copied)" : "");
  return report;
}

}  // namespace studio4d::capture

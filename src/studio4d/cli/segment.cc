// `studio4d segment`: foreground masks of a capture folder, by the paper's
// spherical-colour method (PAPER.md 3.2) or one of the two baselines; a thin
// wrapper over segment::SegmentCapture, which the pipeline calls too.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/segment/segment_capture.h"

namespace studio4d::cli {

int RunSegment(int argc, char** argv) {
  CLI::App app(
      "Segment every frame of a capture into foreground and background: writes "
      "OUT/masks/<camera>/NNNNNN.png (0/255). On synthetic captures, reports mask F1 "
      "against truth/masks.",
      "segment");
  std::string capture_dir, out, method = "spherical", frames;
  bool no_truth = false;
  segment::SegmentCaptureOptions options;
  segment::SphericalOptions& sph = options.segment.spherical;
  segment::CleanOptions& clean = options.segment.clean;
  app.add_option("--capture", capture_dir,
                 "capture folder (capture.json, frames/, and background/ for the "
                 "methods that need it)")
      ->required();
  app.add_option("--out", out, "result folder; masks go to OUT/masks/")->required();
  app.add_option("--method", method,
                 "spherical (the paper's), rgb or mog2 (these need background/ "
                 "plates); chroma (green/blue screen) or dark (black background)")
      ->capture_default_str();
  std::string key = "green";
  app.add_option("--key", key, "chroma: the screen's colour, green or blue")
      ->capture_default_str();
  app.add_option("--key-ratio", options.segment.chroma.ratio,
                 "chroma: screen where the key channel is this many times the others")
      ->capture_default_str();
  app.add_option("--dark-threshold", options.segment.dark.threshold,
                 "dark: foreground above this brightest-channel level (0: Otsu per "
                 "image)")
      ->capture_default_str();
  app.add_option("--frames", frames, "frame range A:B (B exclusive), A: or all");
  app.add_option("--k", sph.k, "spherical: threshold mu_D + k * s")
      ->capture_default_str();
  app.add_option("--rho-weight", sph.rho_weight,
                 "spherical: weight of the rho difference")
      ->capture_default_str();
  app.add_option("--theta-weight", sph.theta_weight, "spherical: weight of theta")
      ->capture_default_str();
  app.add_option("--phi-weight", sph.phi_weight, "spherical: weight of phi")
      ->capture_default_str();
  app.add_option("--dark-rho", sph.dark_rho,
                 "spherical: brightness below which the angles fade out (0 = off)")
      ->capture_default_str();
  app.add_option("--rgb-threshold", options.segment.rgb.threshold,
                 "rgb: largest channel difference (grey levels)")
      ->capture_default_str();
  app.add_option("--mog2-var-threshold", options.segment.mog2.var_threshold,
                 "mog2: squared Mahalanobis distance threshold")
      ->capture_default_str();
  app.add_option("--open-radius", clean.open_radius, "disc opening radius (px)")
      ->capture_default_str();
  app.add_option("--close-radius", clean.close_radius, "disc closing radius (px)")
      ->capture_default_str();
  app.add_flag("--no-truth", no_truth, "do not score against truth/masks");
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  options.segment.method = segment::ParseMethod(method);
  if (key != "green" && key != "blue") {
    ThrowInputError("--key must be green or blue, got '{}'", key);
  }
  options.segment.chroma.key =
      key == "green" ? segment::KeyColour::kGreen : segment::KeyColour::kBlue;
  options.frames = frames;
  options.score_truth = !no_truth;
  try {
    options.Check();
  } catch (const InputError&) {
    throw;
  } catch (const CheckError& e) {
    ThrowInputError("bad option: {}", e.message());
  }
  const capture::CaptureInfo capture = capture::OpenCapture(capture_dir);
  const segment::SegmentCaptureReport report =
      segment::SegmentCapture(capture, options, out);
  spdlog::info("segment ({}): {} cameras x {} frames in {:.1f} s -> {}/masks",
               segment::MethodName(options.segment.method), report.num_cameras,
               report.num_frames, report.seconds, out);
  if (report.num_warnings > 0) {
    spdlog::warn("segment: {} masks came with warnings (see above)", report.num_warnings);
  }
  if (report.scored) {
    spdlog::info(
        "segment: mask F1 against truth: mean {:.4f}, worst {:.4f}, mean IoU {:.4f}",
        report.mean_f1, report.min_f1, report.mean_iou);
  }
  return 0;
}

}  // namespace studio4d::cli

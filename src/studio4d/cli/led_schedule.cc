// `studio4d led-schedule`: the trigger and LED ring plan of the rig, see
// acquire/led_schedule.h.
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/acquire/led_schedule.h"
#include "studio4d/acquire/rig_config.h"
#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/rig.h"

namespace studio4d::cli {

int RunLedSchedule(int argc, char** argv) {
  CLI::App app(
      "Plan the LED rings (one around each camera) and the camera triggers within a "
      "frame "
      "period: no camera exposes while a ring it sees is on, and the rings stay on as "
      "much "
      "as possible. Writes OUT/led_schedule.json and OUT/led_schedule.h (for the "
      "micro-controller) and reports the duty cycle.",
      "led-schedule");
  std::string calib, rig_path, out, objective = "light";
  acquire::LedScheduleOptions options;
  std::vector<double> exposure;
  double fps = 0;
  app.add_option("--calib", calib, "calib.json of the rig (camera poses)")->required();
  app.add_option("--rig", rig_path,
                 "RIG.json for the frame rate and exposures (optional)");
  app.add_option("--fps", fps, "frame rate (default: RIG.json's, else 25)");
  app.add_option(
      "--exposure-us", exposure,
      "exposure in us: one for all cameras or one per camera (default: RIG.json's, "
      "else 5000)");
  app.add_option("--objective", objective,
                 "light: most rings lit during each exposure; duty: longest LED on time "
                 "(all cameras expose together)")
      ->capture_default_str();
  app.add_option("--guard-us", options.guard_us, "margin around each exposure")
      ->capture_default_str();
  app.add_option("--ring-radius", options.ring.radius_m, "LED ring radius, metres")
      ->capture_default_str();
  app.add_option("--beam-angle", options.ring.beam_half_angle_deg,
                 "half-angle of the LEDs' beam, degrees")
      ->capture_default_str();
  app.add_option("--out", out, "folder for led_schedule.json and led_schedule.h")
      ->required();
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  if (objective != "light" && objective != "duty") {
    ThrowInputError("--objective: '{}' is neither light nor duty", objective);
  }
  options.objective = objective == "light"
                          ? acquire::LedScheduleOptions::Objective::kLight
                          : acquire::LedScheduleOptions::Objective::kDutyCycle;
  const core::Rig rig = core::ReadCalibJson(calib);
  if (!rig_path.empty()) {
    const acquire::RigConfig config = acquire::ReadRigConfig(rig_path);
    options.fps = config.fps;
    std::vector<double> per_camera;
    for (const auto& cam : rig.cameras) {
      const int i = config.Find(cam.name);
      if (i < 0) {
        ThrowInputError(
            "{}: has no camera '{}' of {}; the two must name the same cameras", rig_path,
            cam.name, calib);
      }
      per_camera.push_back(config.cameras[i].exposure_us.value_or(5000.0));
    }
    options.exposure_us = per_camera;
  }
  if (fps > 0) options.fps = fps;
  if (!exposure.empty()) options.exposure_us = exposure;
  const acquire::LedSchedule schedule = acquire::PlanLedSchedule(rig, options);
  core::WriteFileAtomic(std::filesystem::path(out) / "led_schedule.json",
                        acquire::LedScheduleJson(schedule));
  core::WriteFileAtomic(std::filesystem::path(out) / "led_schedule.h",
                        acquire::LedScheduleHeader(schedule));
  int slots = 0;
  for (int s : schedule.slot) slots = std::max(slots, s + 1);
  double min_duty = 1;
  for (double d : schedule.duty_cycle) min_duty = std::min(min_duty, d);
  int min_lit = static_cast<int>(schedule.cameras.size());
  for (int l : schedule.lit_during_exposure) min_lit = std::min(min_lit, l);
  for (size_t c = 0; c < schedule.cameras.size(); ++c) {
    std::string seen;
    for (int r : schedule.sees[c])
      seen += (seen.empty() ? "" : ",") + schedule.cameras[r];
    spdlog::info(
        "{}: exposes {}-{} us (slot {}), sees rings {}, {} rings lit during its "
        "exposure; its ring on {:.1f}%",
        schedule.cameras[c], schedule.exposure_start_us[c],
        schedule.exposure_start_us[c] + schedule.exposure_us[c], schedule.slot[c],
        seen.empty() ? "none" : seen, schedule.lit_during_exposure[c],
        100 * schedule.duty_cycle[c]);
  }
  spdlog::info(
      "LED duty cycle: mean {:.1f}%, lowest {:.1f}%; {} exposure slots in {} us; "
      "every exposure lit by at least {} rings",
      100 * schedule.mean_duty_cycle(), 100 * min_duty, slots, schedule.period_us,
      min_lit);
  spdlog::info("wrote {}/led_schedule.json and {}/led_schedule.h", out, out);
  return 0;
}

}  // namespace studio4d::cli

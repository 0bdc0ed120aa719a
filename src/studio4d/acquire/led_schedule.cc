// LED ring visibility and the exposure/LED plan: greedy slot assignment
// refined by single moves, then exact window arithmetic in whole
// microseconds so the C header carries the very windows that were checked.
#include "studio4d/acquire/led_schedule.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <numbers>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "studio4d/core/error.h"

namespace studio4d::acquire {

using Eigen::Vector3d;

void LedRingOptions::Check() const {
  if (!(radius_m > 0 && radius_m < 2)) {
    ThrowInputError("--ring-radius: {} m must be in (0, 2)", radius_m);
  }
  if (!(beam_half_angle_deg > 0 && beam_half_angle_deg <= 90)) {
    ThrowInputError("--beam-angle: {} degrees must be in (0, 90]", beam_half_angle_deg);
  }
  if (samples < 4) ThrowInputError("ring samples: {} must be at least 4", samples);
}

void LedScheduleOptions::Check(int num_cameras) const {
  if (!(fps > 0 && fps <= 1000)) ThrowInputError("--fps: {} must be in (0, 1000]", fps);
  if (exposure_us.size() != 1 && static_cast<int>(exposure_us.size()) != num_cameras) {
    ThrowInputError(
        "--exposure-us: {} values for {} cameras; give one, or one per camera",
        exposure_us.size(), num_cameras);
  }
  for (double e : exposure_us) {
    if (!(e > 0 && e < 1e6 / fps)) {
      ThrowInputError(
          "--exposure-us: {} us must be positive and under the period ({:.0f} us)", e,
          1e6 / fps);
    }
  }
  if (!(guard_us >= 0 && guard_us < 1e5)) {
    ThrowInputError("--guard-us: {} must be in [0, 100000)", guard_us);
  }
  if (num_cameras > 32) {
    ThrowInputError("the rig has {} cameras; the controller table holds at most 32",
                    num_cameras);
  }
  ring.Check();
}

double LedSchedule::mean_duty_cycle() const {
  double s = 0;
  for (double d : duty_cycle) s += d;
  return duty_cycle.empty() ? 0 : s / duty_cycle.size();
}

bool LedSchedule::RingOn(int ring, int t_us) const {
  for (const Window& w : ring_on[ring]) {
    if (t_us >= w.first && t_us < w.second) return true;
  }
  return false;
}

bool LedSchedule::Exposing(int camera, int t_us) const {
  return t_us >= exposure_start_us[camera] &&
         t_us < exposure_start_us[camera] + exposure_us[camera];
}

std::vector<std::vector<int>> RingsSeen(const core::Rig& rig,
                                        const LedRingOptions& options) {
  options.Check();
  const int n = rig.size();
  const double cos_beam =
      std::cos(options.beam_half_angle_deg * std::numbers::pi / 180.0);
  std::vector<std::vector<int>> sees(n);
  for (int i = 0; i < n; ++i) {  // ring i
    const core::Camera& owner = rig.cameras[i];
    const Vector3d centre = owner.CentreInWorld();
    // The ring lies in the owner's image plane: its x and y axes in the world.
    const Vector3d ax = owner.R.row(0).transpose();
    const Vector3d ay = owner.R.row(1).transpose();
    const Vector3d forward = owner.R.row(2).transpose();
    for (int j = 0; j < n; ++j) {  // camera j
      if (j == i) continue;
      const core::Camera& viewer = rig.cameras[j];
      const Vector3d to_viewer = (viewer.CentreInWorld() - centre).normalized();
      if (forward.dot(to_viewer) < cos_beam) continue;  // outside the beam
      bool seen = false;
      for (int s = 0; s < options.samples && !seen; ++s) {
        const double a = 2 * std::numbers::pi * s / options.samples;
        const Vector3d p =
            centre + options.radius_m * (std::cos(a) * ax + std::sin(a) * ay);
        seen = viewer.Sees(p);
      }
      if (seen) sees[j].push_back(i);
    }
  }
  return sees;
}

namespace {

// Rings lit during the exposures of a slot's cameras, summed over them,
// and the rings the slot switches off.
std::pair<int, int> SlotLightAndOff(const std::vector<int>& members,
                                    const std::vector<std::vector<int>>& sees,
                                    int num_rings) {
  std::set<int> off;
  for (int c : members) off.insert(sees[c].begin(), sees[c].end());
  const int n_off = static_cast<int>(off.size());
  return {static_cast<int>(members.size()) * (num_rings - n_off), n_off};
}

std::vector<Window> Merge(std::vector<Window> w) {
  std::sort(w.begin(), w.end());
  std::vector<Window> out;
  for (const Window& x : w) {
    if (!out.empty() && x.first <= out.back().second) {
      out.back().second = std::max(out.back().second, x.second);
    } else {
      out.push_back(x);
    }
  }
  return out;
}

}  // namespace

LedSchedule PlanLedSchedule(const core::Rig& rig, const LedScheduleOptions& options) {
  const int n = rig.size();
  if (n == 0) ThrowInputError("the rig has no cameras");
  options.Check(n);
  LedSchedule out;
  out.period_us = static_cast<int>(std::floor(1e6 / options.fps));
  out.guard_us = static_cast<int>(std::ceil(options.guard_us));
  for (const auto& c : rig.cameras) out.cameras.push_back(c.name);
  out.sees = RingsSeen(rig, options.ring);
  out.exposure_us.resize(n);
  for (int c = 0; c < n; ++c) {
    const double e =
        options.exposure_us.size() == 1 ? options.exposure_us[0] : options.exposure_us[c];
    out.exposure_us[c] = static_cast<int>(std::ceil(e));
  }
  // Slots of the longest exposure plus a guard on each side.
  const int slot_us = *std::max_element(out.exposure_us.begin(), out.exposure_us.end()) +
                      2 * out.guard_us;
  const int num_slots = options.objective == LedScheduleOptions::Objective::kDutyCycle
                            ? std::min(1, out.period_us / slot_us)
                            : std::min(n, out.period_us / slot_us);
  if (num_slots < 1) {
    ThrowInputError(
        "--exposure-us: an exposure of {} us plus guards of {} us does not fit in "
        "the {} us period",
        slot_us - 2 * out.guard_us, out.guard_us, out.period_us);
  }
  // Greedy: cameras that see the most rings first, each into the slot where
  // it costs the least light; then single moves while any improves.
  std::vector<int> order(n);
  for (int c = 0; c < n; ++c) order[c] = c;
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return out.sees[a].size() > out.sees[b].size(); });
  std::vector<std::vector<int>> slots(num_slots);
  out.slot.assign(n, -1);
  // Light first; among equal light, fewer ring-slots off (longer on time).
  const auto total = [&] {
    int light = 0, off = 0;
    for (const auto& s : slots) {
      const auto [l, o] = SlotLightAndOff(s, out.sees, n);
      light += l;
      off += o;
    }
    return light * (n * n + 1) - off;
  };
  for (int c : order) {
    int best = 0, best_light = INT32_MIN;
    for (int s = 0; s < num_slots; ++s) {
      slots[s].push_back(c);
      const int light = total();
      slots[s].pop_back();
      if (light > best_light) best = s, best_light = light;
    }
    slots[best].push_back(c);
    out.slot[c] = best;
  }
  for (bool improved = true; improved;) {
    improved = false;
    for (int c = 0; c < n; ++c) {
      const int from = out.slot[c];
      const int before = total();
      for (int s = 0; s < num_slots; ++s) {
        if (s == from) continue;
        std::erase(slots[from], c);
        slots[s].push_back(c);
        if (total() > before) {
          out.slot[c] = s;
          improved = true;
          break;
        }
        slots[s].pop_back();
        slots[from].push_back(c);
      }
    }
  }
  // Times: slot s starts at s * slot_us; its exposures begin after a guard.
  out.exposure_start_us.resize(n);
  for (int c = 0; c < n; ++c)
    out.exposure_start_us[c] = out.slot[c] * slot_us + out.guard_us;
  out.ring_on.assign(n, {});
  out.duty_cycle.assign(n, 1.0);
  for (int r = 0; r < n; ++r) {
    std::vector<Window> off;
    for (int c = 0; c < n; ++c) {
      if (std::find(out.sees[c].begin(), out.sees[c].end(), r) == out.sees[c].end())
        continue;
      off.push_back({out.exposure_start_us[c] - out.guard_us,
                     out.exposure_start_us[c] + out.exposure_us[c] + out.guard_us});
    }
    off = Merge(off);
    int t = 0, on = 0;
    for (const Window& w : off) {
      if (w.first > t) out.ring_on[r].push_back({t, w.first});
      on += std::max(0, w.first - t);
      t = w.second;
    }
    if (t < out.period_us) out.ring_on[r].push_back({t, out.period_us});
    on += std::max(0, out.period_us - t);
    out.duty_cycle[r] = static_cast<double>(on) / out.period_us;
  }
  out.lit_during_exposure.assign(n, 0);
  for (int c = 0; c < n; ++c) {
    const int b = out.exposure_start_us[c], e = b + out.exposure_us[c];
    for (int r = 0; r < n; ++r) {
      for (const Window& w : out.ring_on[r]) {
        if (w.first <= b && w.second >= e) ++out.lit_during_exposure[c];
      }
    }
  }
  return out;
}

std::string LedScheduleJson(const LedSchedule& s) {
  using nlohmann::json;
  json j;
  j["period_us"] = s.period_us;
  j["guard_us"] = s.guard_us;
  j["cameras"] = json::array();
  j["rings"] = json::array();
  for (size_t c = 0; c < s.cameras.size(); ++c) {
    json sees = json::array();
    for (int r : s.sees[c]) sees.push_back(s.cameras[r]);
    j["cameras"].push_back({{"name", s.cameras[c]},
                            {"exposure_start_us", s.exposure_start_us[c]},
                            {"exposure_us", s.exposure_us[c]},
                            {"slot", s.slot[c]},
                            {"sees", sees},
                            {"lit_rings", s.lit_during_exposure[c]}});
    json on = json::array();
    for (const Window& w : s.ring_on[c]) on.push_back({w.first, w.second});
    j["rings"].push_back(
        {{"name", s.cameras[c]}, {"on", on}, {"duty_cycle", s.duty_cycle[c]}});
  }
  j["mean_duty_cycle"] = s.mean_duty_cycle();
  return j.dump(2) + "\n";
}

std::string LedScheduleHeader(const LedSchedule& s) {
  const size_t n = s.cameras.size();
  // Every time at which a trigger line or a ring changes.
  std::set<int> times = {0};
  for (size_t c = 0; c < n; ++c) {
    times.insert(s.exposure_start_us[c]);
    times.insert(s.exposure_start_us[c] + s.exposure_us[c]);
    for (const Window& w : s.ring_on[c]) {
      times.insert(w.first);
      if (w.second < s.period_us) times.insert(w.second);
    }
  }
  std::string rows;
  int count = 0;
  uint32_t last_triggers = UINT32_MAX, last_rings = UINT32_MAX;
  for (int t : times) {
    if (t >= s.period_us) continue;
    uint32_t triggers = 0, rings = 0;
    for (size_t c = 0; c < n; ++c) {
      if (s.Exposing(static_cast<int>(c), t)) triggers |= 1u << c;
      if (s.RingOn(static_cast<int>(c), t)) rings |= 1u << c;
    }
    if (triggers == last_triggers && rings == last_rings) continue;
    last_triggers = triggers, last_rings = rings;
    rows += fmt::format("    {{{:6d}u, 0x{:08x}u, 0x{:08x}u}},\n", t, triggers, rings);
    ++count;
  }
  std::string names;
  for (const auto& c : s.cameras) names += fmt::format("\"{}\", ", c);
  return fmt::format(
      "/* LED and trigger schedule of the studio, written by `studio4d led-schedule`.\n"
      " * Bit k of `triggers` is camera k's trigger line (high while it exposes),\n"
      " * bit k of `rings` the driver of the LED ring around camera k (1 = on).\n"
      " * Repeat every S4D_PERIOD_US: at each event's time_us, set both ports.\n"
      " * Mean LED duty cycle {:.1f}%. */\n"
      "#ifndef STUDIO4D_LED_SCHEDULE_H\n"
      "#define STUDIO4D_LED_SCHEDULE_H\n\n"
      "#include <stdint.h>\n\n"
      "#define S4D_PERIOD_US {}u\n"
      "#define S4D_NUM_CAMERAS {}u\n"
      "#define S4D_NUM_EVENTS {}u\n\n"
      "typedef struct {{\n  uint32_t time_us;\n  uint32_t triggers;\n  uint32_t "
      "rings;\n}} "
      "s4d_event_t;\n\n"
      "static const char* const s4d_camera_names[S4D_NUM_CAMERAS] = {{{}}};\n\n"
      "static const s4d_event_t s4d_events[S4D_NUM_EVENTS] = {{\n{}}};\n\n"
      "#endif /* STUDIO4D_LED_SCHEDULE_H */\n",
      100 * s.mean_duty_cycle(), s.period_us, n, count, names, rows);
}

}  // namespace studio4d::acquire

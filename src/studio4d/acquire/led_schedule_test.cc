// The LED schedule on the reference rig (12 ring cameras + 1 on top): which
// rings each camera sees, and, checked microsecond by microsecond against
// both the schedule and the C header's event table, that no camera ever
// exposes while a ring it sees is lit.
#include "studio4d/acquire/led_schedule.h"

#include <cstdio>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "studio4d/core/test_util.h"
#include "studio4d/synth/studio.h"

namespace studio4d::acquire {
namespace {

bool Contains(const std::vector<int>& v, int x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

TEST(LedSchedule, RingCamerasSeeTheRingsOppositeNotTheirNeighbours) {
  const core::Rig rig = synth::MakeStudioRig(synth::Preset::kStudio, 1);
  ASSERT_EQ(rig.size(), 13);
  const auto sees = RingsSeen(rig, {});
  for (int c = 0; c < 12; ++c) {
    EXPECT_FALSE(Contains(sees[c], c));
    EXPECT_TRUE(Contains(sees[c], (c + 6) % 12)) << "cam" << c << " opposite";
    EXPECT_FALSE(Contains(sees[c], (c + 1) % 12)) << "cam" << c << " neighbour";
    EXPECT_FALSE(Contains(sees[c], (c + 11) % 12)) << "cam" << c << " neighbour";
  }
  // A ring camera looks across the studio and slightly down: the top
  // camera's ring, above its field of view, and shining down, is not in it.
  for (int c = 0; c < 12; ++c) EXPECT_FALSE(Contains(sees[c], 12)) << c;
  // A narrow beam hides every ring from every camera that is not in front.
  LedRingOptions narrow;
  narrow.beam_half_angle_deg = 5;
  const auto few = RingsSeen(rig, narrow);
  for (int c = 0; c < 12; ++c) {
    EXPECT_LE(few[c].size(), 1u) << c;
  }
}

// Decodes the C header's event table into (time, triggers, rings) rows: every
// "{T u, 0xXXXXXXXX u, 0xXXXXXXXX u}" (without std::regex, whose libstdc++
// code trips GCC 12's -Wmaybe-uninitialized under the sanitizer builds).
std::vector<std::array<uint64_t, 3>> Events(const std::string& header) {
  std::vector<std::array<uint64_t, 3>> out;
  for (size_t at = header.find('{'); at != std::string::npos;
       at = header.find('{', at + 1)) {
    unsigned long long time = 0, triggers = 0, rings = 0;
    char close = 0;
    if (std::sscanf(header.c_str() + at, "{%lluu, 0x%8llxu, 0x%8llxu%c", &time, &triggers,
                    &rings, &close) == 4 &&
        close == '}') {
      out.push_back({time, triggers, rings});
    }
  }
  return out;
}

class LedScheduleObjective
    : public ::testing::TestWithParam<LedScheduleOptions::Objective> {};

TEST_P(LedScheduleObjective, NoCameraEverExposesWhileARingItSeesIsOn) {
  const core::Rig rig = synth::MakeStudioRig(synth::Preset::kStudio, 1);
  LedScheduleOptions options;  // 25 fps, 5 ms exposures, 200 us guards
  options.objective = GetParam();
  const bool light = GetParam() == LedScheduleOptions::Objective::kLight;
  const LedSchedule s = PlanLedSchedule(rig, options);
  const int n = rig.size();
  const std::string header = LedScheduleHeader(s);
  const auto events = Events(header);
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events.front()[0], 0u);
  ASSERT_NE(header.find("#define S4D_PERIOD_US 40000u"), std::string::npos);
  ASSERT_NE(header.find("#define S4D_NUM_EVENTS " + std::to_string(events.size()) + "u"),
            std::string::npos);
  std::vector<int> on_us(n, 0), exposed_us(n, 0);
  size_t e = 0;
  int violations = 0, header_mismatches = 0;
  for (int t = 0; t < s.period_us; ++t) {
    while (e + 1 < events.size() && events[e + 1][0] <= static_cast<uint64_t>(t)) ++e;
    for (int c = 0; c < n; ++c) {
      if (s.RingOn(c, t)) ++on_us[c];
      const bool exposing = s.Exposing(c, t);
      if (exposing) ++exposed_us[c];
      if (exposing != bool(events[e][1] >> c & 1)) ++header_mismatches;
      if (s.RingOn(c, t) != bool(events[e][2] >> c & 1)) ++header_mismatches;
      if (!exposing) continue;
      for (int r : s.sees[c]) {
        if (s.RingOn(r, t)) ++violations;
        // The guard holds too: the ring is off guard_us either side.
        if (s.RingOn(r, std::max(0, t - s.guard_us)) ||
            s.RingOn(r, std::min(s.period_us - 1, t + s.guard_us))) {
          ++violations;
        }
      }
    }
  }
  EXPECT_EQ(violations, 0);
  EXPECT_EQ(header_mismatches, 0);
  for (int c = 0; c < n; ++c) {
    EXPECT_EQ(exposed_us[c], 5000) << c;  // every camera exposes once a period
    EXPECT_NEAR(s.duty_cycle[c], on_us[c] / double(s.period_us), 1e-9) << c;
    // Each exposure is lit by the rings the camera does not see, less the
    // ones its slot mates need off: a ring camera sees 5 of the 13 rings.
    EXPECT_LE(s.lit_during_exposure[c], n - static_cast<int>(s.sees[c].size())) << c;
    if (light) {
      EXPECT_GE(s.lit_during_exposure[c], 6) << c;
    }
  }
  // kLight: 7 slots of 5.4 ms; cameras that see 4 of the same 5 rings share
  // one, so each ring is off in 3 slots (59.5%); the top camera's ring,
  // which nobody sees, is always on. kDutyCycle: one shared slot, every ring
  // off 5.4 ms of 40 (86.5%), but during the exposures only the top ring is lit.
  if (light) {
    EXPECT_GT(s.mean_duty_cycle(), 0.6);
  } else {
    EXPECT_NEAR(s.mean_duty_cycle(), (12 * (1 - 5.4 / 40) + 1) / 13, 1e-6);
    EXPECT_EQ(s.lit_during_exposure[0], 1);
  }
  const auto j = nlohmann::json::parse(LedScheduleJson(s));
  EXPECT_EQ(j["cameras"].size(), 13u);
  EXPECT_EQ(j["rings"][3]["duty_cycle"], s.duty_cycle[3]);
}

INSTANTIATE_TEST_SUITE_P(Objectives, LedScheduleObjective,
                         ::testing::Values(LedScheduleOptions::Objective::kLight,
                                           LedScheduleOptions::Objective::kDutyCycle));

TEST(LedSchedule, EveryCameraInItsOwnSlotWhenTheyFit) {
  const core::Rig rig = synth::MakeStudioRig(synth::Preset::kStudio, 1);
  LedScheduleOptions options;
  options.exposure_us = {2000};
  options.guard_us = 100;
  const LedSchedule s = PlanLedSchedule(rig, options);
  std::set<int> slots(s.slot.begin(), s.slot.end());
  EXPECT_EQ(slots.size(), 13u);
  // Alone in its slot, a camera's exposure is lit by every ring it does not see.
  for (int c = 0; c < 13; ++c) {
    EXPECT_EQ(s.lit_during_exposure[c], 13 - static_cast<int>(s.sees[c].size())) << c;
  }
}

TEST(LedSchedule, BadOptionsNameTheField) {
  const core::Rig rig = synth::MakeStudioRig(synth::Preset::kStudio, 1);
  LedScheduleOptions options;
  options.exposure_us = {39800};
  core::ExpectInputError([&] { PlanLedSchedule(rig, options); },
                         "--exposure-us: an exposure of 39800 us plus guards of 200 us");
  options.exposure_us = {1000, 2000};
  core::ExpectInputError([&] { PlanLedSchedule(rig, options); },
                         "--exposure-us: 2 values for 13 cameras");
  options.exposure_us = {5000};
  options.ring.beam_half_angle_deg = 120;
  core::ExpectInputError([&] { PlanLedSchedule(rig, options); }, "--beam-angle");
}

}  // namespace
}  // namespace studio4d::acquire

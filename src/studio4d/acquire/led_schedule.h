// The studio's LED lighting plan. An LED ring sits around every camera's
// lens; a micro-controller triggers the cameras and switches the rings so
// that no camera exposes while a ring it can see is lit (it would look into
// the LEDs), while as many rings as possible light the actor during each
// exposure and the rings stay on as much of the time as possible.
//
// RingsSeen() decides which rings each camera sees from the calibrated rig:
// a ring is seen when part of it projects into the camera's image (lens
// distortion included) and the camera lies inside the rings' beam. The
// planner then gives cameras exposure slots within the frame period,
// grouping cameras that see the same rings, and switches each ring off
// exactly around the exposures of the cameras that see it.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "studio4d/core/rig.h"

namespace studio4d::acquire {

struct LedRingOptions {
  // Radius of the LED ring around the lens, metres. Default 0.12.
  double radius_m = 0.12;
  // The LEDs shine within this angle of the camera's optical axis; a camera
  // outside the cone is not dazzled by that ring. Default 60 degrees.
  double beam_half_angle_deg = 60.0;
  // Points along the ring tested against each camera's image. Default 24.
  int samples = 24;
  void Check() const;  // InputError naming the field
};

struct LedScheduleOptions {
  // kLight: as many rings as possible lit during every exposure (cameras
  // that see the same rings share exposure slots; the rest expose apart),
  // then the longest on time. kDutyCycle: the longest on time alone (every
  // camera exposes at once; each exposure then sees the fewest rings lit).
  enum class Objective { kLight, kDutyCycle };
  Objective objective = Objective::kLight;
  double fps = 25.0;
  // Exposure per camera in microseconds (one value: every camera).
  std::vector<double> exposure_us = {5000.0};
  // Margin on both sides of an exposure during which the rings it needs off
  // stay off: LED switching time plus trigger jitter. Default 200 us.
  double guard_us = 200.0;
  LedRingOptions ring;
  void Check(int num_cameras) const;  // InputError naming the field
};

// A window [begin_us, end_us) within the period.
using Window = std::pair<int, int>;

struct LedSchedule {
  int period_us = 40000;
  int guard_us = 200;
  std::vector<std::string> cameras;          // ring k is the ring around camera k
  std::vector<std::vector<int>> sees;        // per camera: the rings it sees
  std::vector<int> slot;                     // per camera: its exposure slot
  std::vector<int> exposure_start_us;        // per camera, trigger time in the period
  std::vector<int> exposure_us;              // per camera
  std::vector<std::vector<Window>> ring_on;  // per ring: its on windows
  std::vector<double> duty_cycle;            // per ring: on time / period
  std::vector<int> lit_during_exposure;      // per camera: rings on all through it
  double mean_duty_cycle() const;

  // Which rings are on and which cameras expose at time t (us, in [0, period)).
  bool RingOn(int ring, int t_us) const;
  bool Exposing(int camera, int t_us) const;
};

// Per camera, the rings it sees (never its own).
std::vector<std::vector<int>> RingsSeen(const core::Rig& rig,
                                        const LedRingOptions& options);

// InputError naming the field when the exposures do not fit the period.
LedSchedule PlanLedSchedule(const core::Rig& rig, const LedScheduleOptions& options);

// {"period_us", "guard_us", "cameras": [{"name", "exposure_start_us",
// "exposure_us", "sees", "lit_rings"}], "rings": [{"name", "on", "duty_cycle"}],
// "mean_duty_cycle"}
std::string LedScheduleJson(const LedSchedule& schedule);
// A C header for the micro-controller: the period, and a table of switch
// events (time, camera trigger lines, ring drivers as bit masks).
std::string LedScheduleHeader(const LedSchedule& schedule);

}  // namespace studio4d::acquire

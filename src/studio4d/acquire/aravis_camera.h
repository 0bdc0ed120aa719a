// The GigE Vision layer (Aravis): the only code that talks to cameras. It
// lists what is on the network and turns RIG.json entries into configured
// FrameStreams for the recorder; everything above it runs without cameras.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "studio4d/acquire/recorder.h"
#include "studio4d/acquire/rig_config.h"

namespace studio4d::acquire {

struct DeviceInfo {
  std::string id;  // Aravis device id ("Vendor-Serial"): what RIG.json "id" may name
  std::string vendor, model, serial, address, protocol;
  // Filled when the camera could be opened (it may be in use elsewhere).
  std::vector<std::string> pixel_formats;
  int sensor_width = 0, sensor_height = 0;
  std::string open_error;  // why pixel_formats is empty
};

// Every camera Aravis finds (GigE Vision broadcast discovery on every
// interface; USB3 Vision too). With `open`, each is opened for its pixel
// formats and sensor size.
std::vector<DeviceInfo> ListCameras(bool open = true);

// Opens and configures the rig's cameras: pixel format, region, frame rate,
// exposure, gain, trigger, packet size, each where the camera offers the
// feature (a warning names what a camera lacks). InputError naming the
// camera and the RIG.json field when a camera is not found, refuses a
// setting, or lacks the pixel format.
std::vector<std::unique_ptr<FrameStream>> OpenCameras(const RigConfig& rig);

}  // namespace studio4d::acquire

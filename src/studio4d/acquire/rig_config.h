// RIG.json: which GigE Vision cameras a studio PC records and how they are
// set up (pixel format, exposure, gain, frame rate, trigger, region), read
// with the project's error contract: a bad field is an InputError naming the
// file, the camera and the field.
//
//   {"fps": 25, "trigger": "off", "pixel_format": "BayerRG8",
//    "exposure_us": 8000, "gain": 0,
//    "cameras": [{"name": "cam00", "id": "127.0.0.2"},
//                {"name": "cam01", "id": "Aravis-Fake-GV02", "gain": 2,
//                 "white_balance": [1.6, 1.0, 1.9]}]}
//
// Top-level pixel_format, exposure_us, gain, width, height, packet_size and
// white_balance are defaults that a camera's own entry overrides.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace studio4d::acquire {

// The pixel formats studio4d records, by their GenICam (PFNC) names.
enum class PixelFormat : uint32_t {
  kMono8 = 0x01080001,
  kBayerRG8 = 0x01080009,  // R at (0,0), B at (1,1)
  kRGB8 = 0x02180014,      // packed R, G, B bytes
};
const char* PixelFormatName(PixelFormat format);
// InputError listing the known names.
PixelFormat ParsePixelFormat(const std::string& name, const std::string& where);
// PixelFormat from its PFNC code; nullopt for formats studio4d does not record.
std::optional<PixelFormat> PixelFormatFromCode(uint32_t code);
int BytesPerPixel(PixelFormat format);

struct CameraConfig {
  // Name in the recording and the capture folder (cam00, ...). Required.
  std::string name;
  // Which physical camera: its Aravis device id ("Vendor-Serial"), its IP
  // address, or its serial number. Required.
  std::string id;
  PixelFormat pixel_format = PixelFormat::kBayerRG8;
  // Exposure time in microseconds; nullopt leaves the camera's setting.
  std::optional<double> exposure_us;
  // Analogue gain in the camera's units; nullopt leaves the camera's setting.
  std::optional<double> gain;
  // Image region from the sensor's top left; unset keeps the camera's.
  std::optional<int> width;
  std::optional<int> height;
  // GigE Vision stream packet size in bytes; 0 negotiates the largest the
  // path carries (jumbo frames on a studio network, 64 KiB on loopback).
  int packet_size = 0;
  // Per-channel gains R, G, B that `extract` applies (white balance measured
  // once on a grey card). Default 1, 1, 1.
  std::array<double, 3> white_balance = {1.0, 1.0, 1.0};
};

struct RigConfig {
  // Frames per second of every camera. Default 25.
  double fps = 25.0;
  // "off": cameras free-run at fps; or the trigger input line ("Line0", ...)
  // the LED micro-controller drives, the studio's own setup (the cameras'
  // frame rate then follows the controller).
  std::string trigger = "off";
  std::vector<CameraConfig> cameras;
  // Where it was read from, for messages.
  std::string source = "RIG.json";

  // InputError naming the field: fps not in (0, 1000], no cameras, an empty
  // or repeated name or id, non-positive exposure, region or packet size,
  // white balance gains not in (0, 16].
  void Check() const;
  int Find(const std::string& name) const;  // -1 if absent
};

RigConfig ReadRigConfig(const std::filesystem::path& path);
RigConfig ParseRigConfig(const std::string& text, const std::string& source);
// The cameras named in `names`, in that order ("cam00,cam01" on the command
// line); an empty list keeps them all. InputError on an unknown name.
RigConfig SelectCameras(const RigConfig& rig, const std::vector<std::string>& names);
// "cam00,cam01" -> {"cam00", "cam01"}; empty items are an InputError.
std::vector<std::string> SplitCameraList(const std::string& list);

}  // namespace studio4d::acquire

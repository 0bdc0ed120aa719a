// Aravis (GigE Vision / USB3 Vision) behind FrameStream. GLib types stay in
// this file; every GError becomes an InputError that names the camera.
#include "studio4d/acquire/aravis_camera.h"

#include <arv.h>

#include <algorithm>
#include <atomic>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include "studio4d/core/error.h"

namespace studio4d::acquire {

namespace {

std::string Str(const char* s) { return s ? s : ""; }

// Throws an InputError "<where>: <GError message>" and frees the error.
void ThrowIfError(GError* error, const std::string& where) {
  if (!error) return;
  const std::string message = Str(error->message);
  g_error_free(error);
  ThrowInputError("{}: {}", where, message);
}

// Takes a list Aravis allocated (the strings stay Aravis's). Call the
// Aravis function first: `n` is its out-parameter.
std::vector<std::string> TakeStrings(const char** list, guint n) {
  std::vector<std::string> out;
  for (guint i = 0; list && i < n; ++i) out.push_back(Str(list[i]));
  g_free(list);
  return out;
}

class AravisStream : public FrameStream {
 public:
  AravisStream(ArvCamera* camera, CameraDescription description, std::string name)
      : camera_(camera), description_(std::move(description)), name_(std::move(name)) {
    control_lost_handler_ =
        g_signal_connect(arv_camera_get_device(camera_), "control-lost",
                         G_CALLBACK(&AravisStream::OnControlLost), this);
    GError* error = nullptr;
    stream_ = arv_camera_create_stream(camera_, nullptr, nullptr, &error);
    ThrowIfError(error, name_ + ": cannot open the stream");
    const size_t payload = description_.format.payload_bytes();
    // The stream's own buffers: a short queue, since the recorder copies each
    // frame out at once into its ring.
    for (int i = 0; i < 16; ++i) {
      arv_stream_push_buffer(stream_, arv_buffer_new_allocate(payload));
    }
  }
  ~AravisStream() override {
    Stop();
    if (stream_) g_object_unref(stream_);
    g_signal_handler_disconnect(arv_camera_get_device(camera_), control_lost_handler_);
    g_object_unref(camera_);
  }

  const CameraDescription& description() const override { return description_; }

  void Start() override {
    GError* error = nullptr;
    arv_camera_start_acquisition(camera_, &error);
    ThrowIfError(error, name_ + ": cannot start acquisition");
    started_ = true;
  }

  void Stop() override {
    if (!started_) return;
    started_ = false;
    if (current_) Release();
    if (lost_) return;  // nobody to tell
    GError* error = nullptr;
    arv_camera_stop_acquisition(camera_, &error);
    if (error) {
      spdlog::warn("{}: stopping acquisition: {}", name_, Str(error->message));
      g_error_free(error);
    }
  }

  void Abandon() override {
    lost_ = true;
    Stop();
  }

  Status Next(std::chrono::milliseconds timeout, Frame* frame,
              std::string* why) override {
    S4D_CHECK(!current_, "Next() before Release()");
    if (lost_) {
      *why = "control lost (no answer to heartbeats)";
      return Status::kLost;
    }
    ArvBuffer* buffer = arv_stream_timeout_pop_buffer(
        stream_, static_cast<guint64>(timeout.count()) * 1000);
    if (!buffer) return Status::kTimeout;
    current_ = buffer;
    frame->frame_id = arv_buffer_get_frame_id(buffer);
    frame->camera_time_ns = arv_buffer_get_timestamp(buffer);
    frame->host_time_ns = arv_buffer_get_system_timestamp(buffer);
    if (frame->host_time_ns == 0) frame->host_time_ns = HostTimeNs();
    if (arv_buffer_get_status(buffer) != ARV_BUFFER_STATUS_SUCCESS)
      return Status::kIncomplete;
    size_t size = 0;
    frame->data = arv_buffer_get_data(buffer, &size);
    frame->size = size;
    // A frame of another size than configured (a camera reconfigured behind
    // our back) is not stored as if it were this stream's.
    if (size != description_.format.payload_bytes()) return Status::kIncomplete;
    return Status::kFrame;
  }

  void Release() override {
    if (!current_) return;
    arv_stream_push_buffer(stream_, current_);
    current_ = nullptr;
  }

 private:
  static void OnControlLost(ArvDevice*, AravisStream* self) { self->lost_ = true; }

  ArvCamera* camera_;
  ArvStream* stream_ = nullptr;
  ArvBuffer* current_ = nullptr;
  CameraDescription description_;
  std::string name_;
  gulong control_lost_handler_ = 0;
  std::atomic<bool> lost_{false};
  bool started_ = false;
};

bool HasFeature(ArvCamera* camera, const char* feature) {
  GError* error = nullptr;
  const gboolean yes = arv_camera_is_feature_available(camera, feature, &error);
  if (error) g_error_free(error);
  return yes;
}

// Opens one camera and applies its RIG.json settings.
std::unique_ptr<FrameStream> OpenOne(const RigConfig& rig, size_t index,
                                     const std::vector<DeviceInfo>& devices) {
  const CameraConfig& c = rig.cameras[index];
  const std::string at = fmt::format("{}: cameras[{}] ({})", rig.source, index, c.name);
  const auto found =
      std::find_if(devices.begin(), devices.end(), [&](const DeviceInfo& d) {
        return d.id == c.id || d.address == c.id || d.serial == c.id;
      });
  if (found == devices.end()) {
    std::vector<std::string> seen;
    for (const DeviceInfo& d : devices)
      seen.push_back(fmt::format("{} ({})", d.id, d.address));
    ThrowInputError(
        "{}.id: no camera '{}' on the network (found: {}); check the cable and "
        "`studio4d cameras`",
        at, c.id, seen.empty() ? "none" : fmt::format("{}", fmt::join(seen, ", ")));
  }
  GError* error = nullptr;
  ArvCamera* camera = arv_camera_new(found->id.c_str(), &error);
  ThrowIfError(error, fmt::format("{}: cannot open {}", at, found->id));
  // From here the camera is owned by the stream (or released on a throw).
  struct Guard {
    ArvCamera* camera;
    ~Guard() {
      if (camera) g_object_unref(camera);
    }
  } guard{camera};
  const auto set = [&](const char* field, auto&& apply) {
    GError* e = nullptr;
    apply(&e);
    ThrowIfError(e, fmt::format("{}.{}", at, field));
  };

  guint n = 0;
  const char** list =
      arv_camera_dup_available_pixel_formats_as_strings(camera, &n, &error);
  const std::vector<std::string> formats = TakeStrings(list, n);
  ThrowIfError(error, at + ": reading pixel formats");
  const char* want = PixelFormatName(c.pixel_format);
  if (std::find(formats.begin(), formats.end(), want) == formats.end()) {
    ThrowInputError("{}.pixel_format: {} does not offer {} (it offers {})", at, found->id,
                    want, fmt::join(formats, ", "));
  }
  set("pixel_format",
      [&](GError** e) { arv_camera_set_pixel_format_from_string(camera, want, e); });
  if (c.width || c.height) {
    gint x, y, w, h;
    set("width", [&](GError** e) { arv_camera_get_region(camera, &x, &y, &w, &h, e); });
    set("width", [&](GError** e) {
      arv_camera_set_region(camera, 0, 0, c.width.value_or(w), c.height.value_or(h), e);
    });
  }
  // Trigger first: some cameras hide the frame rate while triggered.
  if (HasFeature(camera, "TriggerMode")) {
    if (rig.trigger == "off") {
      set("trigger", [&](GError** e) { arv_camera_clear_triggers(camera, e); });
    } else {
      set("trigger",
          [&](GError** e) { arv_camera_set_trigger(camera, rig.trigger.c_str(), e); });
    }
  } else if (rig.trigger != "off") {
    ThrowInputError("{}: trigger: {} has no trigger control, so it cannot follow '{}'",
                    at, found->id, rig.trigger);
  }
  if (rig.trigger == "off") {
    if (arv_camera_is_frame_rate_available(camera, nullptr)) {
      set("fps", [&](GError** e) { arv_camera_set_frame_rate(camera, rig.fps, e); });
    } else {
      spdlog::warn("{}: no frame rate control; it runs at its own rate", at);
    }
  }
  if (c.exposure_us) {
    if (arv_camera_is_exposure_time_available(camera, nullptr)) {
      set("exposure_us",
          [&](GError** e) { arv_camera_set_exposure_time(camera, *c.exposure_us, e); });
    } else {
      spdlog::warn("{}: no exposure control; exposure_us ignored", at);
    }
  }
  if (c.gain) {
    if (arv_camera_is_gain_available(camera, nullptr)) {
      set("gain", [&](GError** e) { arv_camera_set_gain(camera, *c.gain, e); });
    } else {
      spdlog::warn("{}: no gain control; gain ignored", at);
    }
  }
  if (arv_camera_is_gv_device(camera)) {
    if (c.packet_size > 0) {
      set("packet_size",
          [&](GError** e) { arv_camera_gv_set_packet_size(camera, c.packet_size, e); });
    } else {
      set("packet_size", [&](GError** e) { arv_camera_gv_auto_packet_size(camera, e); });
    }
  }

  CameraDescription d;
  d.device_id = found->id;
  d.vendor = found->vendor;
  d.model = found->model;
  d.serial = found->serial;
  d.address = found->address;
  gint x, y, w, h;
  set("width", [&](GError** e) { arv_camera_get_region(camera, &x, &y, &w, &h, e); });
  d.format = {w, h, c.pixel_format};
  guint payload = 0;
  set("pixel_format", [&](GError** e) { payload = arv_camera_get_payload(camera, e); });
  if (payload != d.format.payload_bytes()) {
    ThrowInputError(
        "{}: {} sends {}-byte frames, not the {} bytes of {}x{} {}; studio4d "
        "records unpadded single-part images only",
        at, found->id, payload, d.format.payload_bytes(), w, h, want);
  }
  spdlog::info("{}: {} {} ({}) {}x{} {}", c.name, found->vendor, found->model,
               found->address, w, h, want);
  guard.camera = nullptr;
  return std::make_unique<AravisStream>(camera, d, c.name);
}

}  // namespace

std::vector<DeviceInfo> ListCameras(bool open) {
  arv_update_device_list();
  std::vector<DeviceInfo> out;
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    DeviceInfo d;
    d.id = Str(arv_get_device_id(i));
    d.vendor = Str(arv_get_device_vendor(i));
    d.model = Str(arv_get_device_model(i));
    d.serial = Str(arv_get_device_serial_nbr(i));
    d.address = Str(arv_get_device_address(i));
    d.protocol = Str(arv_get_device_protocol(i));
    out.push_back(std::move(d));
  }
  if (!open) return out;
  for (DeviceInfo& d : out) {
    GError* error = nullptr;
    ArvCamera* camera = arv_camera_new(d.id.c_str(), &error);
    if (!camera) {
      d.open_error = error ? Str(error->message) : "cannot open";
      if (error) g_error_free(error);
      continue;
    }
    guint n_formats = 0;
    const char** list =
        arv_camera_dup_available_pixel_formats_as_strings(camera, &n_formats, &error);
    d.pixel_formats = TakeStrings(list, n_formats);
    if (error) {
      d.open_error = Str(error->message);
      g_clear_error(&error);
    }
    arv_camera_get_sensor_size(camera, &d.sensor_width, &d.sensor_height, &error);
    if (error) g_clear_error(&error);
    g_object_unref(camera);
  }
  return out;
}

std::vector<std::unique_ptr<FrameStream>> OpenCameras(const RigConfig& rig) {
  rig.Check();
  const std::vector<DeviceInfo> devices = ListCameras(false);
  std::vector<std::unique_ptr<FrameStream>> streams;
  for (size_t i = 0; i < rig.cameras.size(); ++i)
    streams.push_back(OpenOne(rig, i, devices));
  return streams;
}

}  // namespace studio4d::acquire

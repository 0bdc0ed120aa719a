// Capture folder reader: capture.json, folder indexing and validation.
#include "studio4d/capture/capture.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <set>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include "studio4d/capture/videoio.h"

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace studio4d::capture {

namespace {

const std::set<std::string>& ImageExtensions() {
  static const std::set<std::string> extensions = {".png", ".jpg", ".jpeg", ".ppm",
                                                   ".pgm", ".bmp", ".tif",  ".tiff"};
  return extensions;
}

// Indexed images of one camera folder: index -> path.
std::map<int, fs::path> IndexFolder(const fs::path& folder) {
  std::map<int, fs::path> images;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (!entry.is_regular_file()) continue;
    const fs::path& p = entry.path();
    std::string ext = p.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (!ImageExtensions().count(ext)) continue;
    const std::string stem = p.stem().string();
    if (stem.empty() || stem[0] == '.') continue;  // temporaries of atomic writes
    int index = 0;
    const auto [end, err] =
        std::from_chars(stem.data(), stem.data() + stem.size(), index);
    if (err != std::errc() || end != stem.data() + stem.size() || index < 0) {
      ThrowInputError("{}: image name must be a frame number like 000012{}, got '{}'",
                      folder.string(), ext, p.filename().string());
    }
    if (!images.emplace(index, p).second) {
      ThrowInputError("{}: frame {} appears twice ({} and {})", folder.string(), index,
                      images[index].filename().string(), p.filename().string());
    }
  }
  if (ec) ThrowInputError("{}: cannot list folder: {}", folder.string(), ec.message());
  return images;
}

// Indexes <root>/<kind>/<cam>/ for all cameras and checks they agree.
std::vector<int> IndexKind(const fs::path& root, const std::string& kind,
                           const std::vector<std::string>& cameras,
                           std::vector<std::map<int, fs::path>>* per_camera) {
  per_camera->clear();
  const fs::path base = root / kind;
  if (!fs::is_directory(base)) return {};
  for (const auto& camera : cameras) {
    const fs::path folder = base / camera;
    if (!fs::is_directory(folder)) {
      ThrowInputError(
          "{}: camera '{}' has no folder {} (every camera in capture.json needs one)",
          root.string(), camera, (fs::path(kind) / camera).string());
    }
    per_camera->push_back(IndexFolder(folder));
  }
  // Every camera must have exactly the indices of the first.
  const auto& first = per_camera->front();
  for (size_t c = 1; c < cameras.size(); ++c) {
    const auto& other = (*per_camera)[c];
    for (const auto& [index, path] : first) {
      if (!other.count(index)) {
        ThrowInputError(
            "{}: camera '{}' lacks {} frame {} that camera '{}' has ({}); every "
            "camera needs the same frames",
            root.string(), cameras[c], kind, index, cameras[0], path.filename().string());
      }
    }
    for (const auto& [index, path] : other) {
      if (!first.count(index)) {
        ThrowInputError(
            "{}: camera '{}' has {} frame {} ({}) that camera '{}' lacks; every "
            "camera needs the same frames",
            root.string(), cameras[c], kind, index, path.filename().string(), cameras[0]);
      }
    }
  }
  std::vector<int> indices;
  for (const auto& [index, path] : first) indices.push_back(index);
  return indices;
}

// frames/<camera>.<ext> for every camera, if the take is stored as videos
// (empty otherwise); the frame count and size are read from each file.
std::vector<fs::path> FindVideos(const fs::path& root,
                                 const std::vector<std::string>& cameras,
                                 std::vector<int>* indices,
                                 std::vector<cv::Size>* sizes) {
  const fs::path base = root / "frames";
  auto video_of = [&](const std::string& camera) {
    for (const char* ext : {".mp4", ".mkv", ".avi", ".MP4", ".MKV", ".AVI"}) {
      const fs::path p = base / (camera + ext);
      if (fs::is_regular_file(p)) return p;
    }
    return fs::path();
  };
  if (!fs::is_directory(base) || video_of(cameras.front()).empty()) return {};
  std::vector<fs::path> videos;
  int first_count = 0;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const fs::path path = video_of(cameras[c]);
    if (path.empty()) {
      ThrowInputError(
          "{}: camera '{}' has no video frames/{}.mp4 (.mkv, .avi) but camera '{}' has "
          "{}; "
          "store every camera's take the same way",
          root.string(), cameras[c], cameras[c], cameras.front(),
          videos.front().filename().string());
    }
    cv::VideoCapture video(path.string(), cv::CAP_FFMPEG);
    if (!video.isOpened()) {
      ThrowInputError("{}: cannot open the video (not a video, or a codec FFmpeg lacks)",
                      path.string());
    }
    const int count = static_cast<int>(video.get(cv::CAP_PROP_FRAME_COUNT));
    const cv::Size size(static_cast<int>(video.get(cv::CAP_PROP_FRAME_WIDTH)),
                        static_cast<int>(video.get(cv::CAP_PROP_FRAME_HEIGHT)));
    if (count <= 0 || size.area() <= 0) {
      ThrowInputError("{}: the video has no frames (or FFmpeg cannot tell how many)",
                      path.string());
    }
    if (c == 0) {
      first_count = count;
    } else if (count != first_count) {
      ThrowInputError(
          "{}: camera '{}' has {} frames in {} but camera '{}' has {} in {}; camera '{}' "
          "lacks frame {}; every camera needs the same frames",
          root.string(), cameras[c], count, path.filename().string(), cameras.front(),
          first_count, videos.front().filename().string(),
          count < first_count ? cameras[c] : cameras.front(),
          std::min(count, first_count));
    }
    videos.push_back(path);
    sizes->push_back(size);
  }
  indices->clear();
  for (int i = 0; i < first_count; ++i) indices->push_back(i);
  return videos;
}

cv::Size ImageSize(const fs::path& path) {
  // Decoding only the header would be faster; full decode keeps one code path
  // with the truncation checks of core::ReadColorImage.
  return core::ReadColorImage(path).size();
}

}  // namespace

int CaptureInfo::CameraIndex(const std::string& name) const {
  for (int i = 0; i < num_cameras(); ++i) {
    if (cameras[i] == name) return i;
  }
  return -1;
}

// Frame names are NNNNNN.<ext>; the extension is found on disk (png first).
namespace {
fs::path FindImage(const fs::path& folder, int index) {
  const std::string stem = fmt::format("{:06d}", index);
  for (const char* ext :
       {".png", ".jpg", ".ppm", ".jpeg", ".pgm", ".bmp", ".tif", ".tiff"}) {
    fs::path p = folder / (stem + ext);
    if (fs::exists(p)) return p;
  }
  return folder / (stem + ".png");
}
}  // namespace

fs::path CaptureInfo::FramePath(int camera, int index) const {
  return FindImage(root / "frames" / cameras.at(camera), index);
}
fs::path CaptureInfo::BackgroundPath(int camera, int index) const {
  return FindImage(root / "background" / cameras.at(camera), index);
}
fs::path CaptureInfo::CalibrationPath(int camera, int index) const {
  return FindImage(root / "calibration" / cameras.at(camera), index);
}
fs::path CaptureInfo::TruthCalibPath() const { return root / "truth" / "calib.json"; }
fs::path CaptureInfo::TruthMaskPath(int camera, int index) const {
  return root / "truth" / "masks" / cameras.at(camera) / fmt::format("{:06d}.png", index);
}
fs::path CaptureInfo::TruthMeshPath(int index) const {
  return root / "truth" / "meshes" / fmt::format("{:06d}.ply", index);
}

std::vector<int> IndexCameraFolders(const fs::path& dir,
                                    const std::vector<std::string>& cameras) {
  std::vector<std::map<int, fs::path>> per_camera;
  if (!fs::is_directory(dir)) ThrowInputError("{}: folder not found", dir.string());
  fs::path d = dir.lexically_normal();
  if (d.filename().empty()) d = d.parent_path();  // "masks/"
  return IndexKind(d.parent_path(), d.filename().string(), cameras, &per_camera);
}

CaptureInfo OpenCapture(const fs::path& root, const OpenCaptureOptions& options) {
  const fs::path json_path = root / "capture.json";
  if (!fs::is_directory(root)) {
    ThrowInputError("{}: capture folder not found", root.string());
  }
  if (!fs::exists(json_path)) {
    ThrowInputError(
        "{}: no capture.json; is this a capture folder? (see docs/capture.md)",
        root.string());
  }
  json doc;
  try {
    doc = json::parse(core::ReadTextFile(json_path));
  } catch (const json::exception& e) {  // parse_error, or out_of_range for 1e999
    ThrowInputError("{}: not valid JSON ({})", json_path.string(), e.what());
  }
  CaptureInfo info;
  info.root = root;
  auto fail = [&](const std::string& what) {
    ThrowInputError(
        "{}: {}; expected {{\"cameras\": [\"cam00\", ...], \"fps\": 25, \"board\": "
        "{{\"cols\": 9, \"rows\": 6, \"square\": 0.05}}}}",
        json_path.string(), what);
  };
  if (!doc.is_object() || !doc.contains("cameras") || !doc["cameras"].is_array() ||
      doc["cameras"].empty()) {
    fail("\"cameras\" must be a non-empty array of names");
  }
  std::set<std::string> seen;
  for (const auto& name : doc["cameras"]) {
    if (!name.is_string() || name.get<std::string>().empty()) {
      fail("camera names must be non-empty strings");
    }
    if (!seen.insert(name.get<std::string>()).second) {
      fail(fmt::format("camera '{}' appears twice", name.get<std::string>()));
    }
    info.cameras.push_back(name.get<std::string>());
  }
  if (doc.contains("fps")) {
    if (!doc["fps"].is_number() || doc["fps"].get<double>() <= 0)
      fail("\"fps\" must be > 0");
    info.fps = doc["fps"].get<double>();
  }
  if (doc.contains("board")) {
    const json& b = doc["board"];
    if (!b.is_object() || !b.value("cols", json()).is_number_integer() ||
        !b.value("rows", json()).is_number_integer() ||
        !b.value("square", json()).is_number()) {
      fail("\"board\" needs integer cols, rows and a number square");
    }
    info.board.cols = b["cols"].get<int>();
    info.board.rows = b["rows"].get<int>();
    info.board.square = b["square"].get<double>();
    if (info.board.cols < 2 || info.board.rows < 2 || info.board.square <= 0) {
      fail("board needs cols, rows >= 2 and square > 0");
    }
  }
  if (doc.contains("bayer")) {
    if (doc["bayer"] == "RGGB") {
      info.bayer = Bayer::kRGGB;
    } else if (doc["bayer"] != "none") {
      fail("\"bayer\" must be \"RGGB\" or \"none\"");
    }
  }

  if (doc.contains("volume")) {
    const json& v = doc["volume"];
    CaptureVolume volume;
    bool ok = v.is_object() && v.contains("min") && v.contains("max") &&
              v["min"].is_array() && v["max"].is_array() && v["min"].size() == 3 &&
              v["max"].size() == 3;
    for (int a = 0; ok && a < 3; ++a) {
      ok = v["min"][a].is_number() && v["max"][a].is_number();
      if (!ok) break;
      volume.min[a] = v["min"][a].get<double>();
      volume.max[a] = v["max"][a].get<double>();
      ok = std::isfinite(volume.min[a]) && std::isfinite(volume.max[a]) &&
           volume.min[a] < volume.max[a];
    }
    if (!ok) {
      ThrowInputError(
          "{}: \"volume\" must be {{\"min\": [x, y, z], \"max\": [x, y, z]}} with min < "
          "max "
          "on every axis (metres)",
          json_path.string());
    }
    info.volume = volume;
  }

  std::vector<std::map<int, fs::path>> frames, backgrounds, calibration;
  std::vector<cv::Size> video_sizes;
  info.frame_videos = FindVideos(root, info.cameras, &info.frame_indices, &video_sizes);
  if (!info.frame_videos.empty() && info.bayer != Bayer::kNone) {
    ThrowInputError(
        "{}: capture.json says \"bayer\" but frames/ holds videos; a video stores colour "
        "frames: remove \"bayer\" or store the raw frames as images",
        json_path.string());
  }
  if (info.frame_videos.empty()) {
    info.frame_indices = IndexKind(root, "frames", info.cameras, &frames);
  }
  info.background_indices = IndexKind(root, "background", info.cameras, &backgrounds);
  info.calibration_indices = IndexKind(root, "calibration", info.cameras, &calibration);
  info.has_truth = fs::is_directory(root / "truth");

  // One image size per camera across all of its images.
  info.image_sizes.assign(info.cameras.size(), cv::Size());
  if (!video_sizes.empty()) info.image_sizes = video_sizes;
  for (int c = 0; c < info.num_cameras(); ++c) {
    for (const auto* kind : {&frames, &backgrounds, &calibration}) {
      if (kind->empty()) continue;
      for (const auto& [index, path] : (*kind)[c]) {
        if (!info.image_sizes[c].empty() && !options.check_all_sizes) break;
        const cv::Size size = ImageSize(path);
        if (info.image_sizes[c].empty()) {
          info.image_sizes[c] = size;
        } else if (size != info.image_sizes[c]) {
          ThrowInputError(
              "{}: camera '{}': {} is {}x{} but its other images are {}x{}; one "
              "camera must have one image size",
              root.string(), info.cameras[c], path.string(), size.width, size.height,
              info.image_sizes[c].width, info.image_sizes[c].height);
        }
      }
    }
  }
  return info;
}

namespace {
cv::Mat ReadStored(const CaptureInfo& capture, const fs::path& path) {
  if (capture.bayer == Bayer::kRGGB) return DebayerRggb(core::ReadGrayImage(path));
  return core::ReadColorImage(path);
}
}  // namespace

cv::Mat ReadFrame(const CaptureInfo& capture, int camera, int index) {
  if (!capture.frame_videos.empty()) {
    ThrowInputError(
        "{}: the take is stored as videos ({}); this command reads image folders "
        "frames/<camera>/NNNNNN.png: use `studio4d run`",
        capture.root.string(), capture.frame_videos.at(camera).filename().string());
  }
  return ReadStored(capture, capture.FramePath(camera, index));
}
cv::Mat ReadBackground(const CaptureInfo& capture, int camera, int index) {
  return ReadStored(capture, capture.BackgroundPath(camera, index));
}
cv::Mat ReadCalibrationImage(const CaptureInfo& capture, int camera, int index) {
  return ReadStored(capture, capture.CalibrationPath(camera, index));
}

void WriteCaptureJson(const fs::path& root, const std::vector<std::string>& cameras,
                      double fps, const BoardSpec& board, Bayer bayer,
                      const std::optional<CaptureVolume>& volume) {
  json doc = {
      {"cameras", cameras},
      {"fps", fps},
      {"board", {{"cols", board.cols}, {"rows", board.rows}, {"square", board.square}}}};
  if (bayer == Bayer::kRGGB) doc["bayer"] = "RGGB";
  if (volume) doc["volume"] = {{"min", volume->min}, {"max", volume->max}};
  core::WriteFileAtomic(root / "capture.json", doc.dump(2) + "\n");
}

cv::Mat DebayerRggb(const cv::Mat& mosaic) {
  S4D_CHECK(mosaic.type() == CV_8UC1, "DebayerRggb needs an 8-bit single-channel mosaic");
  cv::Mat bgr;
  // OpenCV names Bayer patterns by the second row's second and third pixels:
  // an RGGB sensor is its "BG" pattern (capture_test checks the colours).
  cv::cvtColor(mosaic, bgr, cv::COLOR_BayerBG2BGR);
  return bgr;
}

cv::Mat MosaicRggb(const cv::Mat& bgr) {
  S4D_CHECK(bgr.type() == CV_8UC3, "MosaicRggb needs an 8-bit BGR image");
  cv::Mat mosaic(bgr.size(), CV_8UC1);
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* in = bgr.ptr<cv::Vec3b>(y);
    uint8_t* out = mosaic.ptr<uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      // R at (even, even), B at (odd, odd), G elsewhere; BGR channel order.
      const int channel = (y % 2 == 0) ? (x % 2 == 0 ? 2 : 1) : (x % 2 == 0 ? 1 : 0);
      out[x] = in[x][channel];
    }
  }
  return mosaic;
}

void WriteVideo(const fs::path& path, const std::vector<fs::path>& images, double fps) {
  if (images.empty()) ThrowInputError("{}: no frames to encode", path.string());
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  int fourcc = 0;
  if (ext == ".mp4") {
    fourcc = cv::VideoWriter::fourcc('a', 'v', 'c', '1');
  } else if (ext == ".avi") {
    fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  } else if (ext == ".mkv") {
    fourcc = cv::VideoWriter::fourcc('F', 'F', 'V', '1');
  } else {
    ThrowInputError("{}: a video must be .mp4, .mkv or .avi", path.string());
  }
  const cv::Mat first = core::ReadColorImage(images.front());
  core::WriteAtomically(path, [&](const fs::path& temporary) {
    cv::VideoWriter writer(temporary.string(), cv::CAP_FFMPEG, fourcc, fps, first.size());
    if (!writer.isOpened()) {
      ThrowInputError("{}: FFmpeg cannot encode {} here (is libavcodec complete?)",
                      path.string(), ext);
    }
    for (const fs::path& image_path : images) {
      const cv::Mat image =
          image_path == images.front() ? first : core::ReadColorImage(image_path);
      if (image.size() != first.size()) {
        ThrowInputError("{}: is {}x{} but {} is {}x{}; a video has one frame size",
                        image_path.string(), image.cols, image.rows,
                        images.front().string(), first.cols, first.rows);
      }
      writer.write(image);
    }
    writer.release();
  });
}

std::vector<int> SelectFrames(const std::vector<int>& available,
                              const std::string& range) {
  if (range.empty()) return available;
  const auto colon = range.find(':');
  auto parse = [&](const std::string& s, int fallback) {
    if (s.empty()) return fallback;
    int value = 0;
    const auto [end, err] = std::from_chars(s.data(), s.data() + s.size(), value);
    if (err != std::errc() || end != s.data() + s.size() || value < 0) {
      ThrowInputError("--frames must be A:B, A: or :B with frame numbers, got '{}'",
                      range);
    }
    return value;
  };
  int first = 0, last = 0;
  if (colon == std::string::npos) {
    first = parse(range, 0);
    last = first + 1;
  } else {
    first = parse(range.substr(0, colon), 0);
    last = parse(range.substr(colon + 1), std::numeric_limits<int>::max());
  }
  std::vector<int> selected;
  for (int index : available) {
    if (index >= first && index < last) selected.push_back(index);
  }
  if (selected.empty()) {
    ThrowInputError("--frames {} selects none of the {} frames ({}..{})", range,
                    available.size(), available.empty() ? 0 : available.front(),
                    available.empty() ? 0 : available.back());
  }
  return selected;
}

}  // namespace studio4d::capture

// Readers of other tools' calibration files and the format sniffer (see
// rig_formats.h).
#include "studio4d/core/rig_formats.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>

#include <spdlog/spdlog.h>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/file_storage.h"

namespace fs = std::filesystem;

namespace studio4d::core {

namespace {

constexpr CalibFormat kAllFormats[] = {
    CalibFormat::kAuto,        CalibFormat::kCalibJson, CalibFormat::kPMatrices,
    CalibFormat::kMiddlebury,  CalibFormat::kColmap,    CalibFormat::kOpenCvYaml,
    CalibFormat::kOpenCvStereo};

[[noreturn]] void ThrowUnknownFormat(const std::string& source, const std::string& why) {
  ThrowInputError("{}: not a calibration file studio4d recognises ({}); formats: {}",
                  source, why, kCalibFormatList);
}

// A text file as lines of whitespace-separated tokens, with the 1-based line
// number of each; '#' comment lines are dropped, blank lines kept (COLMAP's
// images.txt gives them meaning).
struct TextLine {
  int number = 0;
  std::vector<std::string> tokens;
};
std::vector<TextLine> ReadLines(const fs::path& path) {
  std::istringstream in(ReadTextFile(path));
  std::vector<TextLine> lines;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line[0] == '#') continue;
    TextLine l;
    l.number = number;
    std::istringstream tokens(line);
    for (std::string t; tokens >> t;) l.tokens.push_back(t);
    lines.push_back(std::move(l));
  }
  return lines;
}

std::optional<double> ParseNumber(const std::string& token) {
  // strtod accepts "nan" and "inf": the validation after reading names them.
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (end == token.c_str() || *end != '\0') return std::nullopt;
  return v;
}

double Number(const std::string& source, const TextLine& line, size_t i,
              const char* what) {
  const auto v = ParseNumber(line.tokens.at(i));
  if (!v) {
    ThrowInputError("{}:{}: {} must be a number, got '{}'", source, line.number, what,
                    line.tokens[i]);
  }
  return *v;
}

int Integer(const std::string& source, const TextLine& line, size_t i, const char* what) {
  const double v = Number(source, line, i, what);
  if (v != std::floor(v) || std::abs(v) > 1e9) {
    ThrowInputError("{}:{}: {} must be an integer, got '{}'", source, line.number, what,
                    line.tokens[i]);
  }
  return static_cast<int>(v);
}

std::vector<TextLine> NonBlank(std::vector<TextLine> lines) {
  lines.erase(std::remove_if(lines.begin(), lines.end(),
                             [](const TextLine& l) { return l.tokens.empty(); }),
              lines.end());
  return lines;
}

// ---- OpenCV FileStorage helpers -------------------------------------------

// The nodes of one or more FileStorage files, looked up by any of several keys.
class YamlSet {
 public:
  explicit YamlSet(const std::vector<fs::path>& paths) {
    for (const fs::path& path : paths) {
      const std::string text = ReadTextFile(path);
      CheckStorageText(text, path.string());
      auto storage = std::make_unique<cv::FileStorage>();
      try {
        storage->open(text,
                      cv::FileStorage::READ | cv::FileStorage::MEMORY |
                          (path.extension() == ".xml" ? cv::FileStorage::FORMAT_XML
                                                      : cv::FileStorage::FORMAT_YAML));
      } catch (const cv::Exception& e) {
        ThrowInputError("{}: not a valid OpenCV YAML/XML file: {}", path.string(), e.err);
      }
      // OpenCV's parser lets a std::length_error out on some malformed
      // lengths (found by fuzzing): the file is as invalid.
      catch (const std::exception&) {
        ThrowInputError("{}: not a valid OpenCV YAML/XML file", path.string());
      }
      // Every lookup below indexes the top level, which OpenCV asserts is a
      // map (a fuzzed file whose top level was a scalar escaped as an
      // exception): check it once here.
      if (!storage->isOpened() || !storage->root().isMap()) {
        ThrowInputError("{}: not a valid OpenCV YAML/XML file", path.string());
      }
      files_.push_back({path.string(), std::move(storage)});
    }
  }

  bool Has(std::initializer_list<const char*> keys) const {
    for (const auto& f : files_) {
      for (const char* key : keys) {
        if (!(*f.storage)[key].empty()) return true;
      }
    }
    return false;
  }

  // The matrix under the first key found (CV_64F); empty when none.
  cv::Mat Mat(std::initializer_list<const char*> keys, std::string* found_in = nullptr,
              std::string* found_key = nullptr) const {
    for (const auto& f : files_) {
      for (const char* key : keys) {
        const cv::FileNode node = (*f.storage)[key];
        if (node.empty()) continue;
        cv::Mat m = ReadStorageMatrix(node, f.source, key);
        m.convertTo(m, CV_64F);
        if (found_in) *found_in = f.source;
        if (found_key) *found_key = key;
        return m;
      }
    }
    return {};
  }

  std::optional<int> Int(const char* key) const {
    for (const auto& f : files_) {
      const cv::FileNode node = (*f.storage)[key];
      if (node.empty()) continue;
      if (!node.isInt()) {
        ThrowInputError("{}: field '{}' must be an integer", f.source, key);
      }
      return static_cast<int>(node);
    }
    return std::nullopt;
  }

  // Two integers under the first key found: a sequence [w, h] (cv::Size as
  // FileStorage writes it) or a 1x2 / 2x1 matrix.
  std::optional<std::pair<int, int>> Pair(std::initializer_list<const char*> keys) const {
    for (const auto& f : files_) {
      for (const char* key : keys) {
        const cv::FileNode node = (*f.storage)[key];
        if (node.empty()) continue;
        if (node.isSeq() && node.size() == 2 && node[0].isInt() && node[1].isInt()) {
          return std::make_pair(static_cast<int>(node[0]), static_cast<int>(node[1]));
        }
        const cv::Mat m = Mat({key});
        if (m.total() != 2) {
          ThrowInputError("{}: field '{}' must be [width, height]", f.source, key);
        }
        return std::make_pair(static_cast<int>(m.at<double>(0)),
                              static_cast<int>(m.at<double>(1)));
      }
    }
    return std::nullopt;
  }

  std::string Sources() const {
    std::string s;
    for (const auto& f : files_) s += (s.empty() ? "" : " + ") + f.source;
    return s;
  }

 private:
  struct File {
    std::string source;
    std::unique_ptr<cv::FileStorage> storage;
  };
  std::vector<File> files_;
};

Eigen::Matrix3d ToMatrix3(const cv::Mat& m, const std::string& source, const char* key) {
  if (m.rows != 3 || m.cols != 3) {
    ThrowInputError("{}: {} must be 3x3, got {}x{}", source, key, m.rows, m.cols);
  }
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) e(r, c) = m.at<double>(r, c);
  }
  return e;
}

// OpenCV distortion vectors have 4, 5, 8, 12 or 14 entries; studio4d models
// the first five, so the rest must be zero.
std::array<double, 5> ToDistortion(const cv::Mat& m, const std::string& source,
                                   const std::string& key) {
  const cv::Mat d = m.reshape(1, 1);
  if (d.total() < 4) {
    ThrowInputError("{}: {} needs 4 or more coefficients, got {}", source, key,
                    d.total());
  }
  std::array<double, 5> dist = {0, 0, 0, 0, 0};
  for (int i = 0; i < static_cast<int>(d.total()); ++i) {
    const double v = d.at<double>(i);
    if (i < 5) {
      dist[i] = v;
    } else if (v != 0.0) {
      ThrowInputError(
          "{}: {} coefficient {} is {}; studio4d supports the 5-term model [k1 k2 p1 p2 "
          "k3] only",
          source, key, i + 1, v);
    }
  }
  return dist;
}

bool IsYamlName(const fs::path& p) {
  const std::string ext = p.extension().string();
  return ext == ".yml" || ext == ".yaml" || ext == ".xml";
}

// The COLMAP folder of an input: the folder itself, or the folder of its
// cameras.txt / images.txt.
std::optional<fs::path> ColmapDir(const std::vector<fs::path>& inputs) {
  std::optional<fs::path> dir;
  for (const fs::path& p : inputs) {
    fs::path d;
    if (fs::is_directory(p)) {
      d = p;
    } else if (p.filename() == "cameras.txt" || p.filename() == "images.txt" ||
               p.filename() == "points3D.txt") {
      d = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    } else {
      return std::nullopt;
    }
    if (dir && fs::weakly_canonical(*dir) != fs::weakly_canonical(d)) return std::nullopt;
    dir = d;
  }
  return dir;
}

}  // namespace

const char* CalibFormatName(CalibFormat format) {
  switch (format) {
    case CalibFormat::kAuto:
      return "auto";
    case CalibFormat::kCalibJson:
      return "calib-json";
    case CalibFormat::kPMatrices:
      return "pmatrices";
    case CalibFormat::kMiddlebury:
      return "middlebury";
    case CalibFormat::kColmap:
      return "colmap";
    case CalibFormat::kOpenCvYaml:
      return "opencv-yaml";
    case CalibFormat::kOpenCvStereo:
      return "opencv-stereo";
  }
  return "?";
}

CalibFormat ParseCalibFormat(const std::string& name) {
  for (CalibFormat f : kAllFormats) {
    if (name == CalibFormatName(f)) return f;
  }
  ThrowInputError("unknown calibration format '{}'; use auto or one of: {}", name,
                  kCalibFormatList);
}

CalibFormat SniffCalibFormat(const std::vector<fs::path>& inputs) {
  if (inputs.empty()) ThrowInputError("no calibration file given");
  if (const auto dir = ColmapDir(inputs)) {
    if (!fs::exists(*dir / "cameras.txt") || !fs::exists(*dir / "images.txt")) {
      ThrowUnknownFormat(inputs[0].string(),
                         "a folder is read as a COLMAP text model, which needs "
                         "cameras.txt and images.txt in it");
    }
    return CalibFormat::kColmap;
  }
  for (const fs::path& p : inputs) {
    if (!fs::exists(p)) ThrowInputError("{}: file not found", p.string());
  }
  const fs::path& first = inputs[0];
  if (std::all_of(inputs.begin(), inputs.end(), IsYamlName)) {
    const YamlSet yaml(inputs);
    if (yaml.Has({"M1", "K1", "cameraMatrix1", "M2", "K2", "cameraMatrix2"}) ||
        (yaml.Has({"R"}) && yaml.Has({"T"}) && inputs.size() > 1)) {
      return CalibFormat::kOpenCvStereo;
    }
    if (yaml.Has({"camera_matrix", "cameraMatrix", "K"})) {
      if (inputs.size() > 1) {
        ThrowInputError(
            "{}: several single-camera OpenCV files; import them with --opencv-yaml "
            "NAME=FILE each",
            yaml.Sources());
      }
      return CalibFormat::kOpenCvYaml;
    }
    ThrowUnknownFormat(yaml.Sources(),
                       "an OpenCV file without camera_matrix, or M1/M2 and R, T");
  }
  if (inputs.size() != 1) {
    ThrowInputError(
        "{} and {} others: only COLMAP (a folder) and OpenCV stereo (two "
        "YAML files) take several files; formats: {}",
        first.string(), inputs.size() - 1, kCalibFormatList);
  }
  if (first.extension() == ".json") return CalibFormat::kCalibJson;
  // Text lists: a count, then one line per camera whose length tells the kind.
  const std::vector<TextLine> lines = NonBlank(ReadLines(first));
  if (lines.size() >= 2 && lines[0].tokens.size() == 1 &&
      ParseNumber(lines[0].tokens[0])) {
    const size_t n = lines[1].tokens.size();
    if (n == 13) return CalibFormat::kPMatrices;
    if (n == 22) return CalibFormat::kMiddlebury;
    ThrowUnknownFormat(first.string(),
                       fmt::format("line {} has {} fields; a P-matrix list has 13, a "
                                   "Middlebury K R t file 22",
                                   lines[1].number, n));
  }
  ThrowUnknownFormat(first.string(),
                     "neither JSON, OpenCV YAML/XML, a COLMAP folder, nor a count "
                     "followed by one line per camera");
}

Rig ReadMiddleburyPar(const fs::path& path, int width, int height) {
  const std::string source = path.string();
  const std::vector<TextLine> lines = NonBlank(ReadLines(path));
  if (lines.empty() || lines[0].tokens.size() != 1 || !ParseNumber(lines[0].tokens[0])) {
    ThrowInputError("{}: line 1 must be the number of cameras; formats: {}", source,
                    kCalibFormatList);
  }
  const int count = Integer(source, lines[0], 0, "the number of cameras");
  if (count <= 0 || count > 100000) {
    ThrowInputError("{}: line 1 must be the number of cameras, got {}", source, count);
  }
  if (static_cast<int>(lines.size()) - 1 != count) {
    ThrowInputError("{}: line 1 says {} cameras but {} lines follow", source, count,
                    lines.size() - 1);
  }
  Rig rig;
  for (int i = 1; i <= count; ++i) {
    const TextLine& line = lines[i];
    if (line.tokens.size() != 22) {
      ThrowInputError(
          "{}:{}: expected 'NAME k11..k33 r11..r33 t1 t2 t3' (22 fields), got {}{}",
          source, line.number, line.tokens.size(),
          line.tokens.size() == 13 ? " (13 = a P-matrix list: use --format pmatrices)"
                                   : "");
    }
    Camera c;
    const fs::path image_name = line.tokens[0];
    c.name = image_name.stem().string();
    for (int k = 0; k < 9; ++k) c.K(k / 3, k % 3) = Number(source, line, 1 + k, "K");
    for (int k = 0; k < 9; ++k) c.R(k / 3, k % 3) = Number(source, line, 10 + k, "R");
    for (int k = 0; k < 3; ++k) c.t(k) = Number(source, line, 19 + k, "t");
    if (width > 0 && height > 0) {
      c.width = width;
      c.height = height;
    } else {
      const fs::path image = path.parent_path() / image_name;
      if (!fs::exists(image)) {
        ThrowInputError(
            "{}: the file has no image size and image {} is not beside it; give the "
            "size (--size WxH)",
            source, image.string());
      }
      cv::Mat im;
      try {
        im = ReadColorImage(image);
      } catch (const InputError& e) {
        ThrowInputError("{}: cannot read the image beside it: {}", source, e.what());
      }
      c.width = im.cols;
      c.height = im.rows;
    }
    if (rig.Find(c.name) >= 0) {
      ThrowInputError("{}:{}: image '{}' appears twice", source, line.number, c.name);
    }
    rig.cameras.push_back(std::move(c));
  }
  ValidateImportedRig(source, &rig);
  return rig;
}

Rig ReadColmapText(const fs::path& dir) {
  const fs::path cameras_path = dir / "cameras.txt", images_path = dir / "images.txt";
  const std::string cameras_source = cameras_path.string();
  const std::string images_source = images_path.string();
  struct Intrinsics {
    int width = 0, height = 0;
    Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
    std::array<double, 5> dist = {0, 0, 0, 0, 0};
  };
  std::map<int, Intrinsics> intrinsics;
  for (const TextLine& line : NonBlank(ReadLines(cameras_path))) {
    if (line.tokens.size() < 4) {
      ThrowInputError("{}:{}: expected 'CAMERA_ID MODEL WIDTH HEIGHT PARAMS...'",
                      cameras_source, line.number);
    }
    const int id = Integer(cameras_source, line, 0, "CAMERA_ID");
    const std::string& model = line.tokens[1];
    Intrinsics in;
    in.width = Integer(cameras_source, line, 2, "WIDTH");
    in.height = Integer(cameras_source, line, 3, "HEIGHT");
    std::vector<double> p;
    for (size_t i = 4; i < line.tokens.size(); ++i) {
      p.push_back(Number(cameras_source, line, i, "a camera parameter"));
    }
    // Parameter counts and order of COLMAP's camera models (src/colmap/sensor/models.h).
    const std::map<std::string, size_t> counts = {
        {"SIMPLE_PINHOLE", 3}, {"PINHOLE", 4}, {"SIMPLE_RADIAL", 4},
        {"RADIAL", 5},         {"OPENCV", 8},  {"FULL_OPENCV", 12}};
    const auto it = counts.find(model);
    if (it == counts.end()) {
      ThrowInputError(
          "{}:{}: camera model {} is not supported; use SIMPLE_PINHOLE, PINHOLE, "
          "SIMPLE_RADIAL, RADIAL, OPENCV or FULL_OPENCV (k4..k6 = 0)",
          cameras_source, line.number, model);
    }
    if (p.size() != it->second) {
      ThrowInputError("{}:{}: {} has {} parameters, got {}", cameras_source, line.number,
                      model, it->second, p.size());
    }
    double fx, fy, cx, cy;
    if (model == "PINHOLE" || model == "OPENCV" || model == "FULL_OPENCV") {
      fx = p[0], fy = p[1], cx = p[2], cy = p[3];
      if (model != "PINHOLE") {
        in.dist = {p[4], p[5], p[6], p[7], model == "FULL_OPENCV" ? p[8] : 0.0};
      }
      if (model == "FULL_OPENCV" && (p[9] != 0 || p[10] != 0 || p[11] != 0)) {
        ThrowInputError(
            "{}:{}: FULL_OPENCV with rational terms k4..k6 is not supported (studio4d's "
            "model is [k1 k2 p1 p2 k3])",
            cameras_source, line.number);
      }
    } else {
      fx = fy = p[0], cx = p[1], cy = p[2];
      if (model == "SIMPLE_RADIAL") in.dist[0] = p[3];
      if (model == "RADIAL") in.dist[0] = p[3], in.dist[1] = p[4];
    }
    in.K << fx, 0, cx - 0.5, 0, fy, cy - 0.5, 0, 0, 1;
    if (!intrinsics.emplace(id, in).second) {
      ThrowInputError("{}:{}: CAMERA_ID {} appears twice", cameras_source, line.number,
                      id);
    }
  }
  if (intrinsics.empty()) ThrowInputError("{}: no cameras", cameras_source);
  Rig rig;
  const std::vector<TextLine> lines = ReadLines(images_path);
  for (size_t i = 0; i < lines.size(); ++i) {
    const TextLine& line = lines[i];
    if (line.tokens.empty()) continue;  // stray blank line between records
    if (line.tokens.size() < 10) {
      ThrowInputError(
          "{}:{}: expected 'IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME', got {} fields",
          images_source, line.number, line.tokens.size());
    }
    ++i;  // the 2D points line of this image (possibly blank) follows
    Eigen::Vector4d q;
    for (int k = 0; k < 4; ++k) q[k] = Number(images_source, line, 1 + k, "a quaternion");
    Camera c;
    for (int k = 0; k < 3; ++k) c.t[k] = Number(images_source, line, 5 + k, "t");
    const int camera_id = Integer(images_source, line, 8, "CAMERA_ID");
    std::string name = line.tokens[9];
    for (size_t k = 10; k < line.tokens.size(); ++k) name += " " + line.tokens[k];
    name = fs::path(name).replace_extension().generic_string();
    std::replace(name.begin(), name.end(), '/', '_');
    c.name = name;
    const auto in = intrinsics.find(camera_id);
    if (in == intrinsics.end()) {
      ThrowInputError("{}:{}: image '{}' uses CAMERA_ID {}, which {} does not define",
                      images_source, line.number, name, camera_id, cameras_source);
    }
    const double norm = q.norm();
    if (!(std::abs(norm - 1.0) <= kRotationTolerance)) {
      ThrowInputError(
          "{}:{}: camera '{}': quaternion has norm {:.6g}, not 1; check QW QX QY QZ",
          images_source, line.number, name, norm);
    }
    c.R = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    c.width = in->second.width;
    c.height = in->second.height;
    c.K = in->second.K;
    c.dist = in->second.dist;
    if (rig.Find(c.name) >= 0) {
      ThrowInputError("{}:{}: image '{}' appears twice", images_source, line.number,
                      name);
    }
    rig.cameras.push_back(std::move(c));
  }
  ValidateImportedRig(images_source, &rig);
  return rig;
}

Rig ReadOpenCvStereo(const std::vector<fs::path>& paths,
                     const CalibImportOptions& options) {
  const YamlSet yaml(paths);
  const std::string source = yaml.Sources();
  int width = options.width, height = options.height;
  if (const auto w = yaml.Int("image_width"), h = yaml.Int("image_height"); w && h) {
    width = *w;
    height = *h;
  } else if (const auto size = yaml.Pair({"imageSize", "image_size"})) {
    width = size->first;
    height = size->second;
  }
  if (width <= 0 || height <= 0) {
    ThrowInputError(
        "{}: no image size (image_width/image_height or imageSize); give it (--size WxH)",
        source);
  }
  Rig rig;
  const std::initializer_list<const char*> k_keys[2] = {{"M1", "K1", "cameraMatrix1"},
                                                        {"M2", "K2", "cameraMatrix2"}};
  const std::initializer_list<const char*> d_keys[2] = {{"D1", "distCoeffs1"},
                                                        {"D2", "distCoeffs2"}};
  for (int i = 0; i < 2; ++i) {
    Camera c;
    c.name = options.stereo_names[i];
    c.width = width;
    c.height = height;
    std::string where, key;
    const cv::Mat k = yaml.Mat(k_keys[i], &where, &key);
    if (k.empty()) {
      ThrowInputError("{}: missing {} (camera matrix of camera {}: M{} or K{})", source,
                      *k_keys[i].begin(), i + 1, i + 1, i + 1);
    }
    c.K = ToMatrix3(k, where, key.c_str());
    const cv::Mat d = yaml.Mat(d_keys[i], &where, &key);
    if (!d.empty()) c.dist = ToDistortion(d, where, key);
    rig.cameras.push_back(std::move(c));
  }
  std::string where;
  const cv::Mat r = yaml.Mat({"R"}, &where);
  if (r.empty()) {
    ThrowInputError("{}: missing R (rotation from the first camera to the second)",
                    source);
  }
  rig.cameras[1].R = ToMatrix3(r, where, "R");
  const cv::Mat t = yaml.Mat({"T"}, &where);
  if (t.empty() || t.total() != 3) {
    ThrowInputError("{}: T must hold 3 numbers (the second camera's translation)",
                    source);
  }
  rig.cameras[1].t = {t.at<double>(0), t.at<double>(1), t.at<double>(2)};
  ValidateImportedRig(source, &rig);
  return rig;
}

CalibImport ImportCalibration(const std::vector<fs::path>& inputs,
                              const CalibImportOptions& options) {
  CalibImport result;
  result.format =
      options.format == CalibFormat::kAuto ? SniffCalibFormat(inputs) : options.format;
  if (inputs.empty()) ThrowInputError("no calibration file given");
  const fs::path& first = inputs[0];
  const bool one = inputs.size() == 1;
  auto need_one = [&] {
    if (!one) {
      ThrowInputError("{} takes one file, got {}", CalibFormatName(result.format),
                      inputs.size());
    }
  };
  switch (result.format) {
    case CalibFormat::kAuto:
      break;
    case CalibFormat::kCalibJson:
      need_one();
      result.rig = ReadCalibJson(first);
      break;
    case CalibFormat::kPMatrices: {
      need_one();
      if (options.width <= 0 || options.height <= 0) {
        ThrowInputError("{}: P matrices carry no image size; give it (--size WxH)",
                        first.string());
      }
      PMatrixImportOptions p;
      p.width = options.width;
      p.height = options.height;
      p.mirror_left_handed = options.mirror_left_handed;
      PMatrixImport imported = ReadPMatrixList(first, p);
      result.rig = std::move(imported.rig);
      result.mirrored_x = imported.mirrored_x;
      break;
    }
    case CalibFormat::kMiddlebury:
      need_one();
      result.rig = ReadMiddleburyPar(first, options.width, options.height);
      break;
    case CalibFormat::kColmap: {
      const auto dir = ColmapDir(inputs);
      if (!dir) {
        ThrowInputError(
            "{}: a COLMAP text model is a folder with cameras.txt and "
            "images.txt",
            first.string());
      }
      result.rig = ReadColmapText(*dir);
      break;
    }
    case CalibFormat::kOpenCvYaml: {
      need_one();
      const std::string name =
          options.camera_name.empty() ? first.stem().string() : options.camera_name;
      result.rig.cameras.push_back(ReadOpenCvYaml(first, name));
      break;
    }
    case CalibFormat::kOpenCvStereo:
      result.rig = ReadOpenCvStereo(inputs, options);
      break;
  }
  return result;
}

}  // namespace studio4d::core

// Rig and its file formats: calib.json, OpenCV YAML, P-matrix lists.
#include "studio4d/core/rig.h"

#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>

#include <spdlog/spdlog.h>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/file_storage.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace studio4d::core {

int Rig::Find(const std::string& name) const {
  for (int i = 0; i < size(); ++i) {
    if (cameras[i].name == name) return i;
  }
  return -1;
}

const Camera& Rig::Get(const std::string& name) const {
  const int index = Find(name);
  if (index < 0) {
    // A real rig has dozens of cameras: name a few, not a 600-character line.
    constexpr int kShown = 6;
    std::string known;
    for (int i = 0; i < size() && i < kShown; ++i) {
      known += (known.empty() ? "" : ", ") + cameras[i].name;
    }
    if (size() > kShown) known += fmt::format(", ... ({} in all)", size());
    ThrowInputError("camera '{}' is not in the rig (cameras: {}); check the camera names",
                    name, known);
  }
  return cameras[index];
}

void Rig::Check() const {
  std::set<std::string> names;
  for (const auto& camera : cameras) {
    S4D_CHECK(!camera.name.empty(), "rig: a camera has an empty name");
    S4D_CHECK(names.insert(camera.name).second, "rig: camera name '{}' appears twice",
              camera.name);
    camera.Check();
  }
}

namespace {

// "K[1][2]" of the first non-finite entry, or empty.
template <typename M>
std::string FirstNonFinite(const M& m, const char* field) {
  for (int r = 0; r < m.rows(); ++r) {
    for (int c = 0; c < m.cols(); ++c) {
      if (std::isfinite(m(r, c))) continue;
      if (m.cols() == 1) return fmt::format("{}[{}] is {}", field, r, m(r, c));
      return fmt::format("{}[{}][{}] is {}", field, r, c, m(r, c));
    }
  }
  return {};
}

}  // namespace

CameraRepair ValidateImportedCamera(const std::string& source, Camera* camera) {
  Camera& c = *camera;
  auto fail = [&](const std::string& what) {
    ThrowInputError("{}: camera '{}': {}", source, c.name, what);
  };
  if (c.name.empty()) ThrowInputError("{}: a camera has an empty name", source);
  if (c.width <= 0 || c.height <= 0) {
    fail(fmt::format("image size must be positive, got {}x{}", c.width, c.height));
  }
  for (const std::string& bad :
       {FirstNonFinite(c.K, "K"), FirstNonFinite(c.R, "R"), FirstNonFinite(c.t, "t")}) {
    if (!bad.empty()) fail(bad + "; every entry must be a finite number");
  }
  for (int i = 0; i < 5; ++i) {
    if (!std::isfinite(c.dist[i])) {
      fail(fmt::format("dist[{}] is {}; every entry must be a finite number", i,
                       c.dist[i]));
    }
  }
  CameraRepair repair;
  if (c.K(1, 0) != 0 || c.K(2, 0) != 0 || c.K(2, 1) != 0) {
    fail(
        fmt::format("K must be upper triangular [fx s cx; 0 fy cy; 0 0 1], got bottom "
                    "row [{} {} {}] and K[1][0] = {}",
                    c.K(2, 0), c.K(2, 1), c.K(2, 2), c.K(1, 0)));
  }
  if (!(c.K(2, 2) > 0)) fail(fmt::format("K[2][2] must be 1, got {}", c.K(2, 2)));
  if (c.K(2, 2) != 1.0) {
    // K and K / K(2,2) project alike (homogeneous pixels).
    c.K /= c.K(2, 2);
    c.K(2, 2) = 1.0;
    repair.k_rescaled = true;
  }
  if (!(c.fx() > 0))
    fail(fmt::format("focal length fx = K[0][0] = {} must be > 0", c.fx()));
  if (!(c.fy() > 0))
    fail(fmt::format("focal length fy = K[1][1] = {} must be > 0", c.fy()));
  const double deviation = (c.R * c.R.transpose() - Eigen::Matrix3d::Identity()).norm();
  repair.rotation_deviation = deviation;
  if (!(deviation <= kRotationTolerance)) {
    fail(
        fmt::format("R is not a rotation: |R R^T - I| = {:.3g} (tolerance {:g}); "
                    "check that R is the 3x3 cam_from_world rotation, row-major",
                    deviation, kRotationTolerance));
  }
  if (c.R.determinant() < 0) {
    fail(
        fmt::format("R is a reflection (det = {:.6f}), not a rotation; the file may "
                    "use a left-handed world frame",
                    c.R.determinant()));
  }
  // Rounding in printed rotations is ~1e-6; our own files round-trip to ~1e-16
  // and are left bit for bit as they are.
  if (deviation > 1e-12) {
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
        c.R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    c.R = svd.matrixU() * svd.matrixV().transpose();
    repair.rotation_repaired = true;
  }
  return repair;
}

void ValidateImportedRig(const std::string& source, Rig* rig) {
  if (rig->cameras.empty()) ThrowInputError("{}: no cameras", source);
  std::set<std::string> names;
  int repaired = 0, rescaled = 0;
  double worst = 0;
  std::string worst_name;
  for (Camera& camera : rig->cameras) {
    if (!names.insert(camera.name).second) {
      ThrowInputError("{}: camera name '{}' appears twice; names must be unique", source,
                      camera.name);
    }
    const CameraRepair r = ValidateImportedCamera(source, &camera);
    rescaled += r.k_rescaled;
    if (!r.rotation_repaired) continue;
    ++repaired;
    spdlog::debug("{}: camera '{}': |R R^T - I| = {:.2g}, re-orthonormalised", source,
                  camera.name, r.rotation_deviation);
    if (r.rotation_deviation > worst) {
      worst = r.rotation_deviation;
      worst_name = camera.name;
    }
  }
  if (repaired > 0) {
    spdlog::warn(
        "{}: {} of {} rotations are orthogonal only to rounding (worst: camera '{}', "
        "|R R^T - I| = {:.2g}); replaced by the nearest rotations",
        source, repaired, rig->size(), worst_name, worst);
  }
  if (rescaled > 0) {
    spdlog::warn("{}: {} cameras have K[2][2] != 1; K divided by it", source, rescaled);
  }
}

namespace {

json MatrixToJson(const Eigen::Matrix3d& m) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}

// Reads calib.json fields with messages that name the file, camera and field.
class CalibReader {
 public:
  explicit CalibReader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const std::string& where, const std::string& what) const {
    ThrowInputError("{}: {}: {}; see docs/formats.md for the calib.json layout", source_,
                    where, what);
  }

  const json& Field(const json& object, const char* key, const std::string& where) const {
    if (!object.is_object()) Fail(where, "expected an object");
    const auto it = object.find(key);
    if (it == object.end()) Fail(where, fmt::format("missing field \"{}\"", key));
    return *it;
  }

  double Number(const json& value, const std::string& where) const {
    if (!value.is_number()) Fail(where, "expected a number");
    const double x = value.get<double>();
    if (!std::isfinite(x)) Fail(where, "not a finite number");
    return x;
  }

  int Int(const json& value, const std::string& where) const {
    if (!value.is_number_integer()) Fail(where, "expected an integer");
    return value.get<int>();
  }

  Eigen::Matrix3d Matrix3(const json& value, const std::string& where) const {
    if (!value.is_array() || value.size() != 3)
      Fail(where, "expected a 3x3 array of rows");
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r) {
      if (!value[r].is_array() || value[r].size() != 3) {
        Fail(where, "expected a 3x3 array of rows");
      }
      for (int c = 0; c < 3; ++c) {
        m(r, c) = Number(value[r][c], fmt::format("{}[{}][{}]", where, r, c));
      }
    }
    return m;
  }

  template <int N>
  Eigen::Matrix<double, N, 1> Vector(const json& value, const std::string& where) const {
    if (!value.is_array() || value.size() != N) {
      Fail(where, fmt::format("expected an array of {} numbers", N));
    }
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) v[i] = Number(value[i], fmt::format("{}[{}]", where, i));
    return v;
  }

 private:
  std::string source_;
};

}  // namespace

std::string CalibToJsonString(const Rig& rig) {
  json cameras = json::array();
  for (const auto& c : rig.cameras) {
    cameras.push_back({{"name", c.name},
                       {"width", c.width},
                       {"height", c.height},
                       {"K", MatrixToJson(c.K)},
                       {"dist", {c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]}},
                       {"R", MatrixToJson(c.R)},
                       {"t", {c.t.x(), c.t.y(), c.t.z()}},
                       {"rms_px", c.rms_px}});
  }
  json root = {{"cameras", cameras}, {"rms_px", rig.rms_px}};
  if (rig.mirrored_x) root["world_mirrored_x"] = true;
  return root.dump(2) + "\n";
}

Rig CalibFromJsonString(const std::string& text, const std::string& source) {
  CalibReader reader(source);
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for 1e999
    ThrowInputError(
        "{}: not valid JSON ({}); see docs/formats.md for the calib.json layout", source,
        e.what());
  }
  Rig rig;
  const json& cameras = reader.Field(root, "cameras", "top level");
  if (!cameras.is_array() || cameras.empty()) {
    reader.Fail("\"cameras\"", "expected a non-empty array");
  }
  for (size_t i = 0; i < cameras.size(); ++i) {
    const json& cj = cameras[i];
    const std::string where = fmt::format("cameras[{}]", i);
    Camera c;
    const json& name = reader.Field(cj, "name", where);
    if (!name.is_string()) reader.Fail(where + ".name", "expected a string");
    c.name = name.get<std::string>();
    const std::string at = fmt::format("camera '{}'", c.name);
    c.width = reader.Int(reader.Field(cj, "width", at), at + ".width");
    c.height = reader.Int(reader.Field(cj, "height", at), at + ".height");
    if (c.width <= 0 || c.height <= 0)
      reader.Fail(at, "width and height must be positive");
    c.K = reader.Matrix3(reader.Field(cj, "K", at), at + ".K");
    const Eigen::Matrix<double, 5, 1> d =
        reader.Vector<5>(reader.Field(cj, "dist", at), at + ".dist");
    for (int k = 0; k < 5; ++k) c.dist[k] = d[k];
    c.R = reader.Matrix3(reader.Field(cj, "R", at), at + ".R");
    c.t = reader.Vector<3>(reader.Field(cj, "t", at), at + ".t");
    if (cj.contains("rms_px")) c.rms_px = reader.Number(cj["rms_px"], at + ".rms_px");
    if (rig.Find(c.name) >= 0) reader.Fail(at, "camera name appears twice");
    rig.cameras.push_back(std::move(c));
  }
  if (root.contains("rms_px")) rig.rms_px = reader.Number(root["rms_px"], "rms_px");
  if (root.contains("world_mirrored_x")) {
    if (!root["world_mirrored_x"].is_boolean()) {
      reader.Fail("\"world_mirrored_x\"", "expected true or false");
    }
    rig.mirrored_x = root["world_mirrored_x"].get<bool>();
  }
  ValidateImportedRig(source, &rig);
  return rig;
}

Rig ReadCalibJson(const fs::path& path) {
  return CalibFromJsonString(ReadTextFile(path), path.string());
}

void WriteCalibJson(const Rig& rig, const fs::path& path) {
  rig.Check();
  WriteFileAtomic(path, CalibToJsonString(rig));
}

Camera ReadOpenCvYaml(const fs::path& path, const std::string& camera_name) {
  // FileStorage aborts loudly on some malformed input; parse from memory so the
  // error names our file.
  const std::string text = ReadTextFile(path);
  const std::string source = path.string();
  CheckStorageText(text, source);
  cv::FileStorage fs_in;
  try {
    fs_in.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY |
                         (path.extension() == ".xml" ? cv::FileStorage::FORMAT_XML
                                                     : cv::FileStorage::FORMAT_YAML));
  } catch (const cv::Exception& e) {
    ThrowInputError("{}: not a valid OpenCV YAML/XML file: {}", source, e.err);
  }
  // OpenCV's parser lets a std::length_error out on some malformed lengths
  // (found by fuzzing): the file is as invalid.
  catch (const std::exception&) {
    ThrowInputError("{}: not a valid OpenCV YAML/XML file", source);
  }
  // Every lookup below indexes the top level, which OpenCV asserts is a map
  // (a fuzzed file whose top level was a scalar escaped as an exception).
  if (!fs_in.isOpened() || !fs_in.root().isMap()) {
    ThrowInputError("{}: not a valid OpenCV YAML/XML file", source);
  }
  auto read_mat = [&](std::initializer_list<const char*> keys, bool required) -> cv::Mat {
    for (const char* key : keys) {
      cv::FileNode node;
      try {
        node = fs_in[key];
      } catch (const cv::Exception& e) {
        ThrowInputError("{}: field '{}' is not a matrix: {}", source, key, e.err);
      }
      if (node.empty()) continue;
      cv::Mat m = ReadStorageMatrix(node, source, key);
      m.convertTo(m, CV_64F);
      return m;
    }
    if (required) {
      ThrowInputError(
          "{}: missing field '{}' (an OpenCV calibration file needs camera_matrix, "
          "distortion_coefficients, image_width, image_height)",
          source, *keys.begin());
    }
    return {};
  };
  auto read_int = [&](const char* key) {
    const cv::FileNode node = fs_in[key];
    if (node.empty() || !node.isInt()) {
      ThrowInputError("{}: missing or non-integer field '{}'", source, key);
    }
    return static_cast<int>(node);
  };
  Camera c;
  c.name = camera_name;
  c.width = read_int("image_width");
  c.height = read_int("image_height");
  const cv::Mat k = read_mat({"camera_matrix", "cameraMatrix", "K"}, true);
  if (k.rows != 3 || k.cols != 3)
    ThrowInputError("{}: camera_matrix must be 3x3", source);
  cv::cv2eigen(k, c.K);
  const cv::Mat d =
      read_mat({"distortion_coefficients", "distCoeffs", "D"}, true).reshape(1, 1);
  if (d.total() < 4)
    ThrowInputError("{}: distortion_coefficients needs 4 or more values", source);
  for (int i = 0; i < 5 && i < static_cast<int>(d.total()); ++i)
    c.dist[i] = d.at<double>(i);
  for (int i = 5; i < static_cast<int>(d.total()); ++i) {
    if (d.at<double>(i) != 0.0) {
      ThrowInputError(
          "{}: distortion coefficient {} is non-zero; studio4d supports the 5-term "
          "model [k1 k2 p1 p2 k3] only",
          source, i + 1);
    }
  }
  const cv::Mat r = read_mat({"R"}, false), rvec = read_mat({"rvec"}, false);
  if (!r.empty()) {
    if (r.rows != 3 || r.cols != 3) ThrowInputError("{}: R must be 3x3", source);
    cv::cv2eigen(r, c.R);
  } else if (!rvec.empty()) {
    if (rvec.total() != 3) ThrowInputError("{}: rvec must have 3 values", source);
    c.R = RotationFromAngleAxis(
        {rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)});
  }
  const cv::Mat t = read_mat({"t", "tvec", "T"}, false);
  if (!t.empty()) {
    if (t.total() != 3) ThrowInputError("{}: t must have 3 values", source);
    c.t = {t.at<double>(0), t.at<double>(1), t.at<double>(2)};
  }
  // A single camera: one warning line naming it if its rotation was repaired.
  Rig one;
  one.cameras.push_back(std::move(c));
  ValidateImportedRig(source, &one);
  return std::move(one.cameras[0]);
}

Camera CameraFromProjectionMatrix(const Eigen::Matrix<double, 3, 4>& P_in, int width,
                                  int height, const std::string& name, bool mirror_x) {
  Eigen::Matrix<double, 3, 4> P = P_in;
  if (!P.allFinite()) ThrowInputError("P matrix of '{}' has non-finite entries", name);
  Eigen::Matrix3d M = P.leftCols<3>();
  const double det = M.determinant();
  if (std::abs(det) < 1e-300) ThrowInputError("P matrix of '{}' is singular", name);
  if (det < 0) {
    if (!mirror_x) {
      ThrowInputError(
          "P matrix of '{}' describes a left-handed world (det < 0): no proper "
          "rotation with positive depth; import with the x-mirror option",
          name);
    }
    P.col(0) = -P.col(0);
    M = P.leftCols<3>();
  }
  // RQ decomposition M = K R through QR of the row-reversed transpose.
  Eigen::Matrix3d flip = Eigen::Matrix3d::Zero();
  flip(0, 2) = flip(1, 1) = flip(2, 0) = 1.0;
  const Eigen::Matrix3d A = (flip * M).transpose();
  Eigen::HouseholderQR<Eigen::Matrix3d> qr(A);
  const Eigen::Matrix3d Q = qr.householderQ();
  const Eigen::Matrix3d Rt = qr.matrixQR().triangularView<Eigen::Upper>();
  Eigen::Matrix3d K = flip * Rt.transpose() * flip;
  Eigen::Matrix3d R = flip * Q.transpose();
  // Make K's diagonal positive: K D, D R with D = diag(sign).
  for (int i = 0; i < 3; ++i) {
    if (K(i, i) < 0) {
      K.col(i) = -K.col(i);
      R.row(i) = -R.row(i);
    }
  }
  Camera c;
  c.name = name;
  c.width = width;
  c.height = height;
  c.t = K.inverse() * P.col(3);
  const double scale = K(2, 2);
  c.K = K / scale;
  c.K(1, 0) = c.K(2, 0) = c.K(2, 1) = 0.0;
  c.K(2, 2) = 1.0;
  c.R = R;
  // K/scale with t unchanged: P/scale = (K/scale)[R|t]; only the overall scale of
  // P changed, which keeps pixels and the sign of w (scale > 0).
  // Numerically degenerate matrices (entries of 1e74, found by fuzzing)
  // decompose into a reflection: not a camera.
  if (!(c.R.determinant() > 0)) {
    ThrowInputError(
        "camera '{}': its P matrix does not decompose into a camera (det R <= 0); is it "
        "a projection matrix?",
        name);
  }
  return c;
}

void PMatrixImportOptions::Check() const {
  S4D_CHECK(
      width > 0 && height > 0,
      "PMatrixImportOptions::width/height must be > 0 (P matrices carry no image size)");
}

PMatrixImport ReadPMatrixList(const fs::path& path, const PMatrixImportOptions& options) {
  options.Check();
  const std::string source = path.string();
  const std::string text = ReadTextFile(path);
  {
    // A K R t list has the same shape with 21 numbers: say so rather than
    // reading its rotation as the next camera's name.
    std::istringstream lines(text);
    std::string first, second;
    std::getline(lines, first);
    std::getline(lines, second);
    std::istringstream tokens(second);
    int n = -1;
    for (std::string token; tokens >> token;) ++n;
    if (n > 0 && n != 12) {
      ThrowInputError(
          "{}: line 2 has {} numbers after the image name, not the 12 of a 3x4 P "
          "matrix{}; {}",
          source, n, n == 21 ? " (21 = K R t: a Middlebury *_par.txt file)" : "",
          "formats: " + std::string(kCalibFormatList));
    }
  }
  std::istringstream in(text);
  long long count = 0;
  if (!(in >> count) || count <= 0 || count > 100000) {
    ThrowInputError("{}: line 1 must be the number of cameras", source);
  }
  // Decide the mirror once for the whole list, so all cameras share one world.
  std::vector<std::pair<std::string, Eigen::Matrix<double, 3, 4>>> entries;
  bool any_left_handed = false;
  for (long long i = 0; i < count; ++i) {
    std::string name;
    Eigen::Matrix<double, 3, 4> P;
    if (!(in >> name)) {
      ThrowInputError("{}: expected {} cameras, found {}", source, count, i);
    }
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        // Read a token, not a double: an istream stops at "nan" or "inf" and
        // the message would blame the count instead of the entry.
        std::string token;
        if (!(in >> token)) {
          ThrowInputError("{}: camera {} ('{}'): expected 12 numbers of a 3x4 matrix",
                          source, i + 1, name);
        }
        const char* begin = token.c_str();
        char* end = nullptr;
        P(r, c) = std::strtod(begin, &end);
        if (end == begin || *end != '\0') {
          ThrowInputError(
              "{}: camera {} ('{}'): entry p{}{} is '{}', not a number; expected 12 "
              "numbers of a 3x4 matrix",
              source, i + 1, name, r + 1, c + 1, token);
        }
        if (!std::isfinite(P(r, c))) {
          ThrowInputError(
              "{}: camera {} ('{}'): entry p{}{} is '{}'; every entry must be a finite "
              "number",
              source, i + 1, name, r + 1, c + 1, token);
        }
      }
    }
    any_left_handed |= P.leftCols<3>().determinant() < 0;
    entries.emplace_back(fs::path(name).stem().string(), P);
  }
  // More entries than the count says: a stale count would silently drop cameras.
  if (std::string rest; in >> rest) {
    ThrowInputError(
        "{}: line 1 says {} cameras but more follow (next: '{}'); fix the count on line "
        "1",
        source, count, rest);
  }
  PMatrixImport result;
  result.mirrored_x = any_left_handed && options.mirror_left_handed;
  for (const auto& [name, P] : entries) {
    Eigen::Matrix<double, 3, 4> p = P;
    if (result.mirrored_x) p.col(0) = -p.col(0);
    try {
      result.rig.cameras.push_back(
          CameraFromProjectionMatrix(p, options.width, options.height, name, false));
    } catch (const InputError& e) {
      ThrowInputError("{}: {}", source, e.what());
    }
  }
  ValidateImportedRig(source, &result.rig);
  result.rig.mirrored_x = result.mirrored_x;
  return result;
}

}  // namespace studio4d::core

// Chessboard detection: coarse OpenCV search, full-resolution sub-pixel
// refinement, validation and canonical corner order (see chessboard.h).
#include "studio4d/calib/chessboard.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"

namespace studio4d::calib {

void Board::Check() const {
  S4D_CHECK(cols >= 2, "Board::cols must be >= 2, got {}", cols);
  S4D_CHECK(rows >= 2, "Board::rows must be >= 2, got {}", rows);
  S4D_CHECK(square > 0 && std::isfinite(square), "Board::square must be > 0, got {}",
            square);
}

void DetectorOptions::Check() const {
  S4D_CHECK(search_max_side_px >= 200,
            "DetectorOptions::search_max_side_px must be >= 200, got {}",
            search_max_side_px);
  S4D_CHECK(
      search_min_side_px >= 0 && search_min_side_px <= search_max_side_px,
      "DetectorOptions::search_min_side_px must be in [0, search_max_side_px], got {}",
      search_min_side_px);
  S4D_CHECK(retry_min_side_px >= 0,
            "DetectorOptions::retry_min_side_px must be >= 0, got {}", retry_min_side_px);
  S4D_CHECK(full_resolution_retry_below >= 0,
            "DetectorOptions::full_resolution_retry_below must be >= 0, got {}",
            full_resolution_retry_below);
  S4D_CHECK(window_fraction > 0 && window_fraction < 0.5,
            "DetectorOptions::window_fraction must be in (0, 0.5), got {}",
            window_fraction);
  S4D_CHECK(min_window_px >= 2 && max_window_px >= min_window_px,
            "DetectorOptions::min_window_px/max_window_px must satisfy 2 <= min <= max, "
            "got {} {}",
            min_window_px, max_window_px);
  S4D_CHECK(border_margin_px >= 0,
            "DetectorOptions::border_margin_px must be >= 0, got {}", border_margin_px);
  S4D_CHECK(max_bend > 0, "DetectorOptions::max_bend must be > 0, got {}", max_bend);
  S4D_CHECK(min_contrast >= 0, "DetectorOptions::min_contrast must be >= 0, got {}",
            min_contrast);
  S4D_CHECK(refine_iterations > 0,
            "DetectorOptions::refine_iterations must be > 0, got {}", refine_iterations);
  S4D_CHECK(refine_epsilon_px > 0,
            "DetectorOptions::refine_epsilon_px must be > 0, got {}", refine_epsilon_px);
}

namespace {

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Mean grey level in a small disc-like square patch (clipped to the image).
double PatchMean(const cv::Mat& gray, const Eigen::Vector2d& centre, int radius) {
  const int x0 = std::max(0, static_cast<int>(std::lround(centre.x())) - radius);
  const int x1 =
      std::min(gray.cols - 1, static_cast<int>(std::lround(centre.x())) + radius);
  const int y0 = std::max(0, static_cast<int>(std::lround(centre.y())) - radius);
  const int y1 =
      std::min(gray.rows - 1, static_cast<int>(std::lround(centre.y())) + radius);
  double sum = 0;
  int n = 0;
  for (int y = y0; y <= y1; ++y) {
    const uint8_t* row = gray.ptr<uint8_t>(y);
    for (int x = x0; x <= x1; ++x) {
      sum += row[x];
      ++n;
    }
  }
  return n > 0 ? sum / n : 0.0;
}

double MinSpacing(const std::vector<Eigen::Vector2d>& c, const Board& board) {
  double best = 1e300;
  for (int j = 0; j < board.rows; ++j) {
    for (int i = 0; i < board.cols; ++i) {
      const int k = j * board.cols + i;
      if (i + 1 < board.cols) best = std::min(best, (c[k + 1] - c[k]).norm());
      if (j + 1 < board.rows) best = std::min(best, (c[k + board.cols] - c[k]).norm());
    }
  }
  return best;
}

// Rows and columns must be smooth curves: a wrong correspondence (two corners
// swapped, a row matched to the wrong edge) shows up as a sharp bend.
bool GridIsRegular(const std::vector<Eigen::Vector2d>& c, const Board& board,
                   double max_bend) {
  auto check = [&](int a, int m, int b) {
    const Eigen::Vector2d chord = c[b] - c[a];
    const double len = chord.norm();
    if (len <= 0) return false;
    return (c[a] + c[b] - 2.0 * c[m]).norm() <= max_bend * len;
  };
  for (int j = 0; j < board.rows; ++j) {
    for (int i = 0; i < board.cols; ++i) {
      const int k = j * board.cols + i;
      if (i > 0 && i + 1 < board.cols && !check(k - 1, k, k + 1)) return false;
      if (j > 0 && j + 1 < board.rows && !check(k - board.cols, k, k + board.cols))
        return false;
    }
  }
  return true;
}

// Where its rows and columns put corner (i, j): the component-wise median of
// its neighbours' linear extrapolations and midpoints.
cv::Point2f GridPrediction(const std::vector<cv::Point2f>& c, const Board& board, int i,
                           int j) {
  auto at = [&](int a, int b) { return c[b * board.cols + a]; };
  std::vector<float> xs, ys;
  auto add = [&](const cv::Point2f& p) {
    xs.push_back(p.x);
    ys.push_back(p.y);
  };
  if (i >= 2) add(2 * at(i - 1, j) - at(i - 2, j));
  if (i + 2 < board.cols) add(2 * at(i + 1, j) - at(i + 2, j));
  if (j >= 2) add(2 * at(i, j - 1) - at(i, j - 2));
  if (j + 2 < board.rows) add(2 * at(i, j + 1) - at(i, j + 2));
  if (i >= 1 && i + 1 < board.cols) add(0.5f * (at(i - 1, j) + at(i + 1, j)));
  if (j >= 1 && j + 1 < board.rows) add(0.5f * (at(i, j - 1) + at(i, j + 1)));
  if (xs.empty()) return at(i, j);
  auto median = [](std::vector<float>& v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  return {median(xs), median(ys)};
}

}  // namespace

bool CanonicalizeCorners(const cv::Mat& gray, const Board& board,
                         const DetectorOptions& options,
                         std::vector<Eigen::Vector2d>* corners, std::string* reason) {
  auto& c = *corners;
  const int cols = board.cols, rows = board.rows;
  S4D_CHECK(static_cast<int>(c.size()) == board.num_corners(),
            "expected {} corners, got {}", board.num_corners(), c.size());
  // Handedness: summed over all cells, so that one distorted cell cannot flip it.
  double cross = 0;
  for (int j = 0; j + 1 < rows; ++j) {
    for (int i = 0; i + 1 < cols; ++i) {
      const int k = j * cols + i;
      cross += Cross(c[k + 1] - c[k], c[k + cols] - c[k]);
    }
  }
  if (cross == 0) {
    *reason = "degenerate grid";
    return false;
  }
  if (cross < 0) {  // mirrored traversal: reverse each row
    for (int j = 0; j < rows; ++j) {
      std::reverse(c.begin() + j * cols, c.begin() + (j + 1) * cols);
    }
  }
  // Colour: mean grey of the two parities of inner squares.
  const int radius = std::max(1, static_cast<int>(0.15 * MinSpacing(c, board)));
  double sum[2] = {0, 0};
  int count[2] = {0, 0};
  for (int j = 0; j + 1 < rows; ++j) {
    for (int i = 0; i + 1 < cols; ++i) {
      const int k = j * cols + i;
      const Eigen::Vector2d centre =
          0.25 * (c[k] + c[k + 1] + c[k + cols] + c[k + cols + 1]);
      sum[(i + j) % 2] += PatchMean(gray, centre, radius);
      ++count[(i + j) % 2];
    }
  }
  const double even = sum[0] / std::max(1, count[0]);
  const double odd = count[1] > 0 ? sum[1] / count[1] : even;
  if (std::abs(even - odd) < options.min_contrast) {
    *reason = "ambiguous colour";
    return false;
  }
  if (board.Unambiguous()) {
    // Square (0, 0) must be dark; a 180-degree turn swaps the parities.
    if (even > odd) std::reverse(c.begin(), c.end());
  } else if (c.front().y() > c.back().y()) {
    // No colour cue: corner 0 nearer the top of the image (consistent within
    // one camera only).
    std::reverse(c.begin(), c.end());
  }
  return true;
}

namespace {

// `mosaic` (RGGB) with the gain of each of a quad's four sites levelled to
// `gray` (the debayered luminance) over the pixels where `region` is set.
cv::Mat LevelledMosaic(const cv::Mat& mosaic, const cv::Mat& gray,
                       const cv::Mat& region) {
  double raw[4] = {0, 0, 0, 0}, luma[4] = {0, 0, 0, 0};
  for (int y = 0; y < mosaic.rows; ++y) {
    const uint8_t* m = mosaic.ptr<uint8_t>(y);
    const uint8_t* g = gray.ptr<uint8_t>(y);
    const uint8_t* inside = region.ptr<uint8_t>(y);
    for (int x = 0; x < mosaic.cols; ++x) {
      if (!inside[x]) continue;
      const int site = 2 * (y & 1) + (x & 1);
      raw[site] += m[x];
      luma[site] += g[x];
    }
  }
  float gain[4];
  for (int k = 0; k < 4; ++k)
    gain[k] = raw[k] > 0 ? static_cast<float>(luma[k] / raw[k]) : 1.0f;
  cv::Mat out(mosaic.size(), CV_8UC1);
  for (int y = 0; y < mosaic.rows; ++y) {
    const uint8_t* m = mosaic.ptr<uint8_t>(y);
    uint8_t* o = out.ptr<uint8_t>(y);
    const float* row_gain = gain + 2 * (y & 1);
    for (int x = 0; x < mosaic.cols; ++x) {
      o[x] = cv::saturate_cast<uint8_t>(m[x] * row_gain[x & 1]);
    }
  }
  return out;
}

Detection Detect(const cv::Mat& gray, const cv::Mat* mosaic, const Board& board,
                 const DetectorOptions& options) {
  Detection result;
  const int longer = std::max(gray.cols, gray.rows);
  double scale = 1.0;
  cv::Mat search = gray;
  if (longer > options.search_max_side_px) {
    scale = static_cast<double>(options.search_max_side_px) / longer;
    cv::resize(gray, search, cv::Size(), scale, scale, cv::INTER_AREA);
    // The true factor after rounding of the size.
    scale = static_cast<double>(search.cols) / gray.cols;
  } else if (longer < options.search_min_side_px) {
    scale = static_cast<double>(options.search_min_side_px) / longer;
    cv::resize(gray, search, cv::Size(), scale, scale, cv::INTER_CUBIC);
    scale = static_cast<double>(search.cols) / gray.cols;
  }
  std::vector<cv::Point2f> found;
  // Plain threshold first: adaptive thresholding with normalisation takes
  // seconds on an image that holds a partial board (measured 7.5 s at 800x600
  // against 11 ms plain and 0.28 s adaptive alone).
  const cv::Size pattern(board.cols, board.rows);
  bool ok = cv::findChessboardCorners(
      search, pattern, found, cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
  if (!ok && options.adaptive_fallback) {
    ok = cv::findChessboardCorners(
        search, pattern, found, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_FAST_CHECK);
  }
  if (!ok || static_cast<int>(found.size()) != board.num_corners()) {
    result.reason = "no board";
    return result;
  }
  // Refinement at full resolution, or in the upscaled copy (refine_upscaled).
  const bool upscaled = scale > 1.0 && options.refine_upscaled;
  cv::Mat refine_image = upscaled ? search : gray;
  if (mosaic) {
    // The quadrilateral of the board's outer inner corners, at full size.
    const int last = board.num_corners() - 1;
    cv::Point outline[4];
    const int ends[4] = {0, board.cols - 1, last, last - board.cols + 1};
    for (int k = 0; k < 4; ++k) {
      const cv::Point2f& p = found[ends[k]];
      outline[k] = cv::Point(static_cast<int>(std::lround((p.x + 0.5) / scale - 0.5)),
                             static_cast<int>(std::lround((p.y + 0.5) / scale - 0.5)));
    }
    cv::Mat region = cv::Mat::zeros(gray.size(), CV_8UC1);
    cv::fillConvexPoly(region, outline, 4, cv::Scalar(255));
    refine_image = LevelledMosaic(*mosaic, gray, region);
    if (upscaled) {
      cv::Mat larger;
      cv::resize(refine_image, larger, search.size(), 0, 0, cv::INTER_CUBIC);
      refine_image = larger;
    }
  }
  const double to_refine = upscaled ? 1.0 : 1.0 / scale;
  const double back = upscaled ? 1.0 / scale : 1.0;
  // Pixel centres at integers in both images: x_b = (x_a + 0.5) * f - 0.5.
  std::vector<cv::Point2f> refined(found.size());
  for (size_t k = 0; k < found.size(); ++k) {
    refined[k] = cv::Point2f(static_cast<float>((found[k].x + 0.5) * to_refine - 0.5),
                             static_cast<float>((found[k].y + 0.5) * to_refine - 0.5));
  }
  std::vector<Eigen::Vector2d> corners(found.size());
  for (size_t k = 0; k < found.size(); ++k) corners[k] = {refined[k].x, refined[k].y};
  const double spacing = MinSpacing(corners, board);
  const int window =
      std::clamp(static_cast<int>(std::lround(options.window_fraction * spacing)),
                 options.min_window_px, options.max_window_px);
  const cv::TermCriteria stop(cv::TermCriteria::EPS + cv::TermCriteria::COUNT,
                              options.refine_iterations, options.refine_epsilon_px);
  cv::cornerSubPix(refine_image, refined, cv::Size(window, window), cv::Size(-1, -1),
                   stop);
  // The search's corners can be farther off than the window reaches: OpenCV
  // put an end corner of a board seen at 50 degrees 5.7 px from the true one
  // (synth studio preset); cornerSubPix found no gradients in its 5 px window
  // and left it exactly where it was, a 0.78 px RMS view. Such a corner is
  // refined again from where its row and column put it, and kept if that
  // refinement found a corner. (A wide first pass for every corner instead
  // lost OpenCV's right05.jpg to a neighbouring saddle; re-refining every
  // corner far from its neighbours' prediction moved good corners of steep
  // views, where the prediction is off.)
  std::vector<cv::Point2f> again;
  std::vector<int> again_index;
  for (int k = 0; k < board.num_corners(); ++k) {
    const cv::Point2f start(static_cast<float>(corners[k].x()),
                            static_cast<float>(corners[k].y()));
    if (std::hypot(refined[k].x - start.x, refined[k].y - start.y) > 1e-4) continue;
    again.push_back(GridPrediction(refined, board, k % board.cols, k / board.cols));
    again_index.push_back(k);
  }
  if (!again.empty()) {
    const std::vector<cv::Point2f> predicted = again;
    cv::cornerSubPix(refine_image, again, cv::Size(window, window), cv::Size(-1, -1),
                     stop);
    for (size_t n = 0; n < again.size(); ++n) {
      const cv::Point2f moved = again[n] - predicted[n];
      if (std::hypot(moved.x, moved.y) > 1e-4) refined[again_index[n]] = again[n];
    }
  }
  for (size_t k = 0; k < found.size(); ++k) {
    corners[k] = {(refined[k].x + 0.5) * back - 0.5, (refined[k].y + 0.5) * back - 0.5};
  }
  const double margin =
      std::max(options.border_margin_px, static_cast<double>(window) * 0.5 * back);
  for (const auto& p : corners) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || p.x() < margin ||
        p.y() < margin || p.x() > gray.cols - 1 - margin ||
        p.y() > gray.rows - 1 - margin) {
      result.reason = "partial (corner at the image border)";
      return result;
    }
  }
  if (!GridIsRegular(corners, board, options.max_bend)) {
    result.reason = "irregular grid";
    return result;
  }
  if (!CanonicalizeCorners(gray, board, options, &corners, &result.reason)) return result;
  result.found = true;
  result.corners = std::move(corners);
  return result;
}

}  // namespace

Detection DetectChessboard(const cv::Mat& image, const Board& board,
                           const DetectorOptions& options) {
  board.Check();
  options.Check();
  S4D_CHECK(!image.empty() && image.depth() == CV_8U &&
                (image.channels() == 1 || image.channels() == 3),
            "DetectChessboard needs an 8-bit grey or BGR image");
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = image;
  }
  return Detect(gray, nullptr, board, options);
}

Detection DetectChessboardInMosaic(const cv::Mat& mosaic_rggb, const Board& board,
                                   const DetectorOptions& options) {
  board.Check();
  options.Check();
  S4D_CHECK(!mosaic_rggb.empty() && mosaic_rggb.type() == CV_8UC1,
            "DetectChessboardInMosaic needs an 8-bit one-channel mosaic");
  cv::Mat bgr, gray;
  // OpenCV's "BG" pattern is an RGGB sensor (capture::DebayerRggb). VNG
  // found more boards on 320x240 mosaics but moved their corners (which the
  // mosaic now refines); bilinear is what the rest of the project uses.
  cv::cvtColor(mosaic_rggb, bgr, cv::COLOR_BayerBG2BGR);
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  return Detect(gray, &mosaic_rggb, board, options);
}

}  // namespace studio4d::calib

// Mask cleaning: disc opening and closing, small-blob removal, small-hole
// filling (see morphology.h).
#include "studio4d/segment/morphology.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"

namespace studio4d::segment {

void CleanOptions::Check() const {
  S4D_CHECK(open_radius >= 0 && open_radius <= 50,
            "open_radius must be in [0, 50], got {}", open_radius);
  S4D_CHECK(close_radius >= 0 && close_radius <= 50,
            "close_radius must be in [0, 50], got {}", close_radius);
  S4D_CHECK(min_blob_fraction >= 0 && min_blob_fraction < 1,
            "min_blob_fraction must be in [0, 1), got {}", min_blob_fraction);
  S4D_CHECK(max_hole_fraction >= 0 && max_hole_fraction < 1,
            "max_hole_fraction must be in [0, 1), got {}", max_hole_fraction);
}

cv::Mat DiscKernel(int radius) {
  S4D_CHECK(radius >= 0, "negative radius {}", radius);
  cv::Mat kernel(2 * radius + 1, 2 * radius + 1, CV_8U);
  for (int dy = -radius; dy <= radius; ++dy) {
    for (int dx = -radius; dx <= radius; ++dx) {
      kernel.at<uint8_t>(dy + radius, dx + radius) =
          dx * dx + dy * dy <= radius * radius + radius ? 1 : 0;
    }
  }
  return kernel;
}

int MinBlobArea(const CleanOptions& options, int64_t pixels) {
  return static_cast<int>(
      std::lround(options.min_blob_fraction * static_cast<double>(pixels)));
}

int MaxHoleArea(const CleanOptions& options, int64_t pixels) {
  return static_cast<int>(
      std::lround(options.max_hole_fraction * static_cast<double>(pixels)));
}

namespace {

// Connected components over runs (maximal horizontal segments of equal
// pixels) with union-find, instead of pixel labelling: a silhouette has a
// few runs per row, so after one scan of the bytes the work is per run.
struct Run {
  int x0, x1;  // [x0, x1)
  int parent;  // union-find over run indices
};

// First index in [x, cols) whose pixel is non-zero (want_set) or zero, else
// cols. Eight pixels at a time: silhouettes are long uniform stretches.
int FindNext(const uint8_t* p, int x, int cols, bool want_set) {
  constexpr uint64_t kOnes = 0x0101010101010101ull, kHighs = 0x8080808080808080ull;
  while (x + 8 <= cols) {
    uint64_t w;
    std::memcpy(&w, p + x, 8);
    // Bytes that are set (want_set) or zero, as their high bit. For zero
    // bytes the classic (w - 1s) & ~w & 0x80s is exact in its lowest flag,
    // the only one used.
    const uint64_t hits = want_set ? w : ((w - kOnes) & ~w & kHighs);
    if (hits != 0) return x + (std::countr_zero(hits) >> 3);
    x += 8;
  }
  while (x < cols && (p[x] != 0) != want_set) ++x;
  return x;
}

int Find(std::vector<Run>& runs, int i) {
  while (runs[i].parent != i) {
    runs[i].parent = runs[runs[i].parent].parent;
    i = runs[i].parent;
  }
  return i;
}

void Unite(std::vector<Run>& runs, int a, int b) {
  a = Find(runs, a);
  b = Find(runs, b);
  if (a < b) {
    runs[b].parent = a;
  } else if (b < a) {
    runs[a].parent = b;
  }
}

// Components of the pixels that are set (foreground) or zero (background),
// 8- or 4-connected. Calls paint(row pointer, x0, x1) for the runs of each
// component for which select(area, touches_image_border) holds.
template <typename Select>
void PaintComponents(cv::Mat* mask, bool foreground, bool eight, uint8_t value,
                     Select select) {
  const int rows = mask->rows, cols = mask->cols;
  std::vector<Run> runs;
  std::vector<int> row_start(rows + 1);
  const int slack = eight ? 1 : 0;
  for (int y = 0; y < rows; ++y) {
    const uint8_t* p = mask->ptr<uint8_t>(y);
    row_start[y] = static_cast<int>(runs.size());
    for (int x = FindNext(p, 0, cols, foreground); x < cols;) {
      const int end = FindNext(p, x, cols, !foreground);
      const int index = static_cast<int>(runs.size());
      runs.push_back({x, end, index});
      x = FindNext(p, end, cols, foreground);
    }
    if (y == 0) continue;
    // Runs of the previous row that touch each run of this one: [a, b) and
    // [c, d) meet when c < b + slack and a < d + slack.
    int j = row_start[y - 1];
    const int prev_end = row_start[y];
    for (int i = row_start[y]; i < static_cast<int>(runs.size()); ++i) {
      while (j < prev_end && runs[j].x1 + slack <= runs[i].x0) ++j;
      for (int k = j; k < prev_end && runs[k].x0 < runs[i].x1 + slack; ++k)
        Unite(runs, i, k);
    }
  }
  row_start[rows] = static_cast<int>(runs.size());
  const int count = static_cast<int>(runs.size());
  std::vector<int64_t> area(count, 0);
  std::vector<uint8_t> border(count, 0);
  for (int y = 0; y < rows; ++y) {
    for (int i = row_start[y]; i < row_start[y + 1]; ++i) {
      const int root = Find(runs, i);
      area[root] += runs[i].x1 - runs[i].x0;
      border[root] |= y == 0 || y == rows - 1 || runs[i].x0 == 0 || runs[i].x1 == cols;
    }
  }
  for (int y = 0; y < rows; ++y) {
    uint8_t* p = mask->ptr<uint8_t>(y);
    for (int i = row_start[y]; i < row_start[y + 1]; ++i) {
      const int root = Find(runs, i);
      if (select(area[root], border[root] != 0)) {
        std::memset(p + runs[i].x0, value, runs[i].x1 - runs[i].x0);
      }
    }
  }
}

}  // namespace

void CleanMask(const CleanOptions& options, cv::Mat* mask) {
  CleanMask(options, mask, static_cast<int64_t>(mask->rows) * mask->cols);
}

void CleanMask(const CleanOptions& options, cv::Mat* mask, int64_t image_pixels) {
  options.Check();
  S4D_CHECK(mask->type() == CV_8UC1, "mask must be CV_8UC1, got type {}", mask->type());
  if (options.open_radius > 0) {
    cv::morphologyEx(*mask, *mask, cv::MORPH_OPEN, DiscKernel(options.open_radius));
  }
  if (options.close_radius > 0) {
    cv::morphologyEx(*mask, *mask, cv::MORPH_CLOSE, DiscKernel(options.close_radius));
  }
  const int min_blob = MinBlobArea(options, image_pixels);
  const int max_hole = MaxHoleArea(options, image_pixels);
  if (min_blob > 1) {
    PaintComponents(mask, /*foreground=*/true, /*eight=*/true, 0,
                    [&](int64_t area, bool) { return area < min_blob; });
  }
  if (max_hole > 1) {
    PaintComponents(
        mask, /*foreground=*/false, /*eight=*/false, 255,
        [&](int64_t area, bool border) { return !border && area < max_hole; });
  }
}

}  // namespace studio4d::segment

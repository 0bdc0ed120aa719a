// Atlas packing and padding (see atlas.h).
#include "studio4d/texture/atlas.h"

#include <algorithm>
#include <numeric>

#include <opencv2/core.hpp>

#include "studio4d/core/error.h"

namespace studio4d::texture {

std::vector<cv::Point> PackShelves(const std::vector<cv::Size>& sizes, int width,
                                   int* height) {
  std::vector<int> order(sizes.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return sizes[a].height > sizes[b].height; });
  std::vector<cv::Point> corners(sizes.size());
  int x = 0, y = 0, shelf = 0;
  for (int i : order) {
    const cv::Size& s = sizes[i];
    S4D_CHECK(s.width <= width, "PackShelves: a {} px wide rectangle in a {} px strip",
              s.width, width);
    if (x + s.width > width) {
      y += shelf;
      x = 0;
      shelf = 0;
    }
    corners[i] = cv::Point(x, y);
    x += s.width;
    shelf = std::max(shelf, s.height);
  }
  *height = y + shelf;
  return corners;
}

void FillPadding(cv::Mat* atlas, cv::Mat* covered, const cv::Rect& rect, int iterations) {
  cv::Mat image = (*atlas)(rect);
  cv::Mat mask = (*covered)(rect);
  std::vector<cv::Point> ring;
  std::vector<cv::Vec3b> ring_colors;
  for (int it = 0; it < iterations; ++it) {
    ring.clear();
    ring_colors.clear();
    for (int y = 0; y < mask.rows; ++y) {
      const uint8_t* m = mask.ptr<uint8_t>(y);
      for (int x = 0; x < mask.cols; ++x) {
        if (m[x]) continue;
        int sum[3] = {0, 0, 0}, count = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          const int yy = y + dy;
          if (yy < 0 || yy >= mask.rows) continue;
          const uint8_t* mm = mask.ptr<uint8_t>(yy);
          const cv::Vec3b* row = image.ptr<cv::Vec3b>(yy);
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx;
            if (xx < 0 || xx >= mask.cols || !mm[xx]) continue;
            for (int k = 0; k < 3; ++k) sum[k] += row[xx][k];
            ++count;
          }
        }
        if (count == 0) continue;
        ring.emplace_back(x, y);
        ring_colors.emplace_back((sum[0] + count / 2) / count,
                                 (sum[1] + count / 2) / count,
                                 (sum[2] + count / 2) / count);
      }
    }
    if (ring.empty()) break;
    for (size_t i = 0; i < ring.size(); ++i) {
      image.at<cv::Vec3b>(ring[i]) = ring_colors[i];
      mask.at<uint8_t>(ring[i]) = 255;
    }
  }
  const cv::Scalar mean = cv::mean(image, mask);
  const cv::Vec3b fill(cv::saturate_cast<uint8_t>(mean[0]),
                       cv::saturate_cast<uint8_t>(mean[1]),
                       cv::saturate_cast<uint8_t>(mean[2]));
  for (int y = 0; y < mask.rows; ++y) {
    uint8_t* m = mask.ptr<uint8_t>(y);
    cv::Vec3b* row = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (!m[x]) row[x] = fill;
    }
  }
}

}  // namespace studio4d::texture

// PSNR, SSIM and the leave-one-out texture protocol (see image_metrics.h).
#include "studio4d/eval/image_metrics.h"

#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"
#include "studio4d/render/rasterizer.h"

namespace studio4d::eval {

namespace {
void CheckPair(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  if (a.size() != b.size() || a.type() != CV_8UC3 || b.type() != CV_8UC3 ||
      mask.size() != a.size() || mask.type() != CV_8UC1) {
    ThrowInputError("image comparison needs two BGR 8-bit images and a mask of one size");
  }
}
}  // namespace

double MaskedPsnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  CheckPair(a, b, mask);
  double sum = 0;
  int64_t count = 0;
  for (int y = 0; y < a.rows; ++y) {
    const cv::Vec3b* pa = a.ptr<cv::Vec3b>(y);
    const cv::Vec3b* pb = b.ptr<cv::Vec3b>(y);
    const uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < a.cols; ++x) {
      if (m[x] <= 127) continue;
      for (int k = 0; k < 3; ++k) {
        const double d = static_cast<double>(pa[x][k]) - pb[x][k];
        sum += d * d;
      }
      ++count;
    }
  }
  if (count == 0) ThrowInputError("image comparison: the mask is empty");
  const double mse = sum / (3.0 * count);
  if (mse == 0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(255.0 * 255.0 / mse);
}

double MaskedSsim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  CheckPair(a, b, mask);
  cv::Mat ga, gb;
  cv::cvtColor(a, ga, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b, gb, cv::COLOR_BGR2GRAY);
  ga.convertTo(ga, CV_32F);
  gb.convertTo(gb, CV_32F);
  const cv::Size window(11, 11);
  const double sigma = 1.5;
  cv::Mat mu_a, mu_b, aa, bb, ab;
  cv::GaussianBlur(ga, mu_a, window, sigma);
  cv::GaussianBlur(gb, mu_b, window, sigma);
  cv::GaussianBlur(ga.mul(ga), aa, window, sigma);
  cv::GaussianBlur(gb.mul(gb), bb, window, sigma);
  cv::GaussianBlur(ga.mul(gb), ab, window, sigma);
  const float c1 = static_cast<float>(std::pow(0.01 * 255, 2));
  const float c2 = static_cast<float>(std::pow(0.03 * 255, 2));
  double sum = 0;
  int64_t count = 0;
  for (int y = 0; y < a.rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < a.cols; ++x) {
      if (m[x] <= 127) continue;
      const float ma = mu_a.at<float>(y, x), mb = mu_b.at<float>(y, x);
      const float va = aa.at<float>(y, x) - ma * ma;
      const float vb = bb.at<float>(y, x) - mb * mb;
      const float cov = ab.at<float>(y, x) - ma * mb;
      sum += ((2 * ma * mb + c1) * (2 * cov + c2)) /
             ((ma * ma + mb * mb + c1) * (va + vb + c2));
      ++count;
    }
  }
  if (count == 0) ThrowInputError("image comparison: the mask is empty");
  return sum / count;
}

LeaveOneOutResult LeaveOneOut(const texture::Texturer& texturer, const mesh::Mesh& mesh,
                              const std::vector<cv::Mat>& images,
                              const std::vector<cv::Mat>& masks, int held_out,
                              const cv::Mat& compare_mask) {
  const core::Rig& rig = texturer.rig();
  S4D_CHECK(held_out >= 0 && held_out < rig.size(), "LeaveOneOut: camera {} of {}",
            held_out, rig.size());
  std::vector<cv::Mat> others = images;
  others[held_out] = cv::Mat();
  const texture::TextureResult textured = texturer.Texture(mesh, others, masks);
  render::RenderOptions options;
  options.lights.clear();  // the texture already holds the studio's light
  const render::Rasterizer rasterizer(rig.cameras[held_out]);
  const render::RenderResult rendered = rasterizer.Render(textured.mesh, options);
  LeaveOneOutResult r;
  r.camera = held_out;
  r.psnr_db = MaskedPsnr(rendered.color, images[held_out], compare_mask);
  r.ssim = MaskedSsim(rendered.color, images[held_out], compare_mask);
  r.summary = textured.summary;
  return r;
}

}  // namespace studio4d::eval

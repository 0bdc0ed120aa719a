// Test-only painted green-room scene: a textured green wall and floor, a
// figure with skin, a bright shirt, dark trousers, black hair and shoes, its
// shadow on the floor (background in the truth), a global illumination gain
// on the frame, per-frame flicker of the background frames and Gaussian
// sensor noise. Small and fast, so unit tests need not run the synthetic
// studio (synth/) for every case. Header-only; not part of the library.
#pragma once

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace studio4d::segment::testing {

struct SceneOptions {
  int width = 320;
  int height = 240;
  int background_frames = 5;
  double noise_sigma = 2.0;  // grey levels
  double gain = 0.92;        // illumination of the take vs the background
  double flicker = 0.03;     // +- relative gain of each background frame
  double shadow = 0.55;      // floor brightness inside the shadow
  uint32_t seed = 1;
};

struct Scene {
  std::vector<cv::Mat> background;
  cv::Mat frame;
  cv::Mat truth;  // CV_8U 0/255
};

inline Scene MakeScene(const SceneOptions& o) {
  std::mt19937 rng(o.seed);
  cv::theRNG().state = o.seed * 7919u + 17u;  // cv::randn below: reproducible
  const cv::Size size(o.width, o.height);
  const int floor_y = o.height * 3 / 5;
  // The empty studio: shaded green wall, darker textured green floor (CV_32FC3).
  cv::Mat studio(size, CV_32FC3);
  cv::Mat texture(size, CV_32F);
  cv::randn(texture, 0.0, 6.0);
  cv::GaussianBlur(texture, texture, cv::Size(5, 5), 1.5);
  for (int y = 0; y < o.height; ++y) {
    for (int x = 0; x < o.width; ++x) {
      const double shade = 0.8 + 0.3 * x / o.width;
      const cv::Vec3f wall(55, 165, 70), floor(40, 120, 45);
      const cv::Vec3f c = (y < floor_y ? wall : floor) * static_cast<float>(shade);
      studio.at<cv::Vec3f>(y, x) = c + cv::Vec3f::all(texture.at<float>(y, x));
    }
  }
  // The take: the figure, painted over the studio; its shadow on the floor.
  cv::Mat take(size, CV_32FC3);
  const int cx = o.width / 2, feet = o.height * 9 / 10;
  const int unit = o.height / 12;
  cv::Mat shadow_mask = cv::Mat::zeros(size, CV_8U);
  cv::ellipse(shadow_mask, cv::Point(cx + 2 * unit, feet), cv::Size(3 * unit, unit / 2),
              0, 0, 360, 255, cv::FILLED);
  for (int y = 0; y < o.height; ++y) {
    for (int x = 0; x < o.width; ++x) {
      cv::Vec3f c = studio.at<cv::Vec3f>(y, x);
      if (shadow_mask.at<uint8_t>(y, x)) c *= static_cast<float>(o.shadow);
      take.at<cv::Vec3f>(y, x) = c;
    }
  }
  cv::Mat truth = cv::Mat::zeros(size, CV_8U);
  auto paint = [&](auto draw, cv::Vec3f bgr) {
    cv::Mat part = cv::Mat::zeros(size, CV_8U);
    draw(part);
    take.setTo(cv::Scalar(bgr[0], bgr[1], bgr[2]), part);
    truth.setTo(255, part);
  };
  const cv::Point head(cx, feet - 10 * unit);
  paint([&](cv::Mat& m) { cv::circle(m, head, unit, 255, cv::FILLED); }, {120, 150, 205});
  paint(
      [&](cv::Mat& m) {
        cv::ellipse(m, head - cv::Point(0, unit / 3), cv::Size(unit, unit * 2 / 3), 0,
                    180, 360, 255, cv::FILLED);
      },
      {18, 22, 28});
  paint(
      [&](cv::Mat& m) {
        cv::rectangle(m, cv::Rect(cx - unit * 3 / 2, feet - 9 * unit, 3 * unit, 4 * unit),
                      255, cv::FILLED);
      },
      {40, 60, 200});
  paint(
      [&](cv::Mat& m) {
        cv::line(m, cv::Point(cx - unit * 3 / 2, feet - 8 * unit),
                 cv::Point(cx - 3 * unit, feet - 5 * unit), 255, unit / 2);
        cv::line(m, cv::Point(cx + unit * 3 / 2, feet - 8 * unit),
                 cv::Point(cx + 3 * unit, feet - 5 * unit), 255, unit / 2);
      },
      {110, 140, 190});
  paint(
      [&](cv::Mat& m) {
        cv::rectangle(m, cv::Rect(cx - unit, feet - 5 * unit, 2 * unit, 5 * unit), 255,
                      cv::FILLED);
      },
      {70, 45, 40});
  paint(
      [&](cv::Mat& m) {
        cv::rectangle(
            m, cv::Rect(cx - unit * 5 / 4, feet - unit / 2, unit * 5 / 2, unit / 2), 255,
            cv::FILLED);
      },
      {8, 8, 10});
  // Camera: gain, noise, rounding to 8 bits.
  auto expose = [&](const cv::Mat& scene, double gain) {
    cv::Mat noise(size, CV_32FC3);
    cv::randn(noise, 0.0, o.noise_sigma);
    cv::Mat out;
    cv::Mat lit = scene * gain + noise;
    lit.convertTo(out, CV_8UC3);  // rounds and saturates
    return out;
  };
  Scene s;
  std::uniform_real_distribution<double> flicker(-o.flicker, o.flicker);
  for (int i = 0; i < o.background_frames; ++i) {
    s.background.push_back(expose(studio, 1.0 + flicker(rng)));
  }
  s.frame = expose(take, o.gain);
  s.truth = truth;
  return s;
}

}  // namespace studio4d::segment::testing

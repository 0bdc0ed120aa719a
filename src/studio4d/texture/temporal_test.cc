// Texture flicker between consecutive frames, measured with the synthetic
// actor's exact correspondences: a surface point of frame f is carried to
// frame f+1 by the rigid motion of the body part it lies on, and the
// textured colours of the two frames at the two points are compared, as
// seen from a camera left out of texturing. With temporal stability on,
// labels stay on their camera and the colours change less.
#include <cstdio>

#include <gtest/gtest.h>

#include "studio4d/hull/visual_hull.h"
#include "studio4d/render/rasterizer.h"
#include "studio4d/synth/studio.h"
#include "studio4d/texture/texturer.h"

namespace studio4d::texture {
namespace {

struct Flicker {
  double mean_levels = 0;  // mean |colour change| over channels
  int64_t samples = 0;
};

// Mean colour change of the surface seen from `camera` between two renders,
// over the pixels of frame a whose point is visible in frame b too.
Flicker MeasureFlicker(const core::Camera& camera, const synth::Actor& actor_a,
                       const synth::Actor& actor_b, const cv::Mat& color_a,
                       const cv::Mat& depth_a, const cv::Mat& color_b,
                       const cv::Mat& depth_b) {
  Flicker f;
  double sum = 0;
  for (int y = 0; y < depth_a.rows; ++y) {
    for (int x = 0; x < depth_a.cols; ++x) {
      const float z = depth_a.at<float>(y, x);
      if (!std::isfinite(z)) continue;
      const auto ray = camera.PixelToUndistorted(Eigen::Vector2d(x, y));
      if (!ray) continue;
      const Eigen::Vector3d in_cam(ray->x() * z, ray->y() * z, z);
      const Eigen::Vector3d p = camera.R.transpose() * (in_cam - camera.t);
      const int part = actor_a.NearestPart(p);
      const Eigen::Vector3d moved = actor_b.parts()[part].world_from_part *
                                    (actor_a.parts()[part].world_from_part.inverse() * p);
      Eigen::Vector2d q;
      if (!camera.Project(moved, &q) || !camera.InImage(q)) continue;
      const int qx = static_cast<int>(std::lround(q.x())),
                qy = static_cast<int>(std::lround(q.y()));
      const float zb = depth_b.at<float>(qy, qx);
      if (!(std::abs(zb - camera.CamFromWorld(moved).z()) < 0.01))
        continue;  // hidden in b
      const cv::Vec3b ca = color_a.at<cv::Vec3b>(y, x),
                      cb = color_b.at<cv::Vec3b>(qy, qx);
      for (int k = 0; k < 3; ++k) sum += std::abs(static_cast<int>(ca[k]) - cb[k]) / 3.0;
      ++f.samples;
    }
  }
  f.mean_levels = f.samples > 0 ? sum / f.samples : 0;
  return f;
}

TEST(TemporalTest, TemporalStabilityReducesFlicker) {
  synth::SynthOptions options;
  options.preset = synth::Preset::kSmall;
  options.motion = synth::Motion::kWalk;
  options.frames = 5;
  options.calibration_frames = 2;
  options.background_frames = 1;
  const synth::SyntheticStudio studio(options);
  const core::Rig& rig = studio.rig();
  const int held = 4;  // left out of texturing, views the flicker
  std::vector<synth::FrameImages> frames;
  std::vector<mesh::Mesh> hulls;
  for (int f = 0; f < 5; ++f) {
    frames.push_back(studio.RenderFrame(f));
    hull::HullOptions h;
    h.voxel_size = 0.01;
    hulls.push_back(hull::ComputeVisualHull(rig, frames.back().masks, h).mesh);
  }
  const render::Rasterizer raster(rig.cameras[held]);
  render::RenderOptions unlit;
  unlit.lights.clear();
  auto flicker = [&](double temporal_weight) {
    TextureOptions o;
    o.temporal_weight = temporal_weight;
    const Texturer texturer(rig, o);
    TemporalState state;
    std::vector<render::RenderResult> renders;
    for (int f = 0; f < 5; ++f) {
      std::vector<cv::Mat> images = frames[f].images;
      images[held] = cv::Mat();
      const TextureResult r = texturer.Texture(hulls[f], images, frames[f].masks,
                                               state.empty() ? nullptr : &state);
      renders.push_back(raster.Render(r.mesh, unlit));
      state = r.NextState();
    }
    double sum = 0;
    for (int f = 0; f + 1 < 5; ++f) {
      sum += MeasureFlicker(rig.cameras[held], studio.ActorAt(f), studio.ActorAt(f + 1),
                            renders[f].color, renders[f].depth, renders[f + 1].color,
                            renders[f + 1].depth)
                 .mean_levels;
    }
    return sum / 4;
  };
  // The photographs themselves change this much at the same points (the
  // actor turns under the studio's lights).
  const render::Rasterizer truth_raster(rig.cameras[held]);
  double photo = 0;
  for (int f = 0; f + 1 < 5; ++f) {
    const render::RenderResult a = truth_raster.Render(frames[f].mesh, unlit);
    const render::RenderResult b = truth_raster.Render(frames[f + 1].mesh, unlit);
    photo += MeasureFlicker(rig.cameras[held], studio.ActorAt(f), studio.ActorAt(f + 1),
                            frames[f].images[held], a.depth, frames[f + 1].images[held],
                            b.depth)
                 .mean_levels /
             4;
  }
  const double off = flicker(0.0), on = flicker(0.5), strong = flicker(2.0);
  std::printf(
      "flicker (mean colour change between frames, 8-bit levels): photographs %.2f, "
      "texture "
      "%.2f without temporal stability, %.2f with weight 0.5, %.2f with weight 2\n",
      photo, off, on, strong);
  EXPECT_LT(on, off);
  EXPECT_LT(strong, off);
}

}  // namespace
}  // namespace studio4d::texture

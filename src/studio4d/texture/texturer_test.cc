// Texturing measured on the synthetic studio's ground truth: leave one
// camera out, texture from the others, render into it, compare with its
// photograph on the true silhouette. Also the defined results on bad input.
#include "studio4d/texture/texturer.h"

#include <numeric>

#include <gtest/gtest.h>

#include "studio4d/core/error.h"
#include "studio4d/eval/image_metrics.h"
#include "studio4d/hull/visual_hull.h"
#include "studio4d/render/rasterizer.h"
#include "studio4d/synth/studio.h"

namespace studio4d::texture {
namespace {

// The small preset's frame 5 (13 cameras at 406x309), rendered once.
struct Scene {
  synth::FrameImages frame;
  core::Rig rig;
  mesh::Mesh hull;
};

const Scene& SmallScene() {
  static const Scene* scene = [] {
    synth::SynthOptions options;
    options.preset = synth::Preset::kSmall;
    options.frames = 6;
    options.calibration_frames = 2;
    options.background_frames = 1;
    const synth::SyntheticStudio studio(options);
    auto* s = new Scene{studio.RenderFrame(5), studio.rig(), {}};
    hull::HullOptions hull_options;
    hull_options.voxel_size = 0.01;
    s->hull = hull::ComputeVisualHull(s->rig, s->frame.masks, hull_options).mesh;
    return s;
  }();
  return *scene;
}

// Mean leave-one-out PSNR and SSIM over a spread of held-out cameras.
struct Score {
  double psnr = 0, ssim = 0;
};
Score LeaveOneOutScore(const mesh::Mesh& mesh, const TextureOptions& options,
                       bool with_masks = true) {
  const Scene& s = SmallScene();
  const Texturer texturer(s.rig, options);
  Score score;
  const std::vector<int> held = {0, 3, 6, 9, 12};
  for (int c : held) {
    const eval::LeaveOneOutResult r = eval::LeaveOneOut(
        texturer, mesh, s.frame.images,
        with_masks ? s.frame.masks : std::vector<cv::Mat>{}, c, s.frame.masks[c]);
    score.psnr += r.psnr_db / held.size();
    score.ssim += r.ssim / held.size();
  }
  return score;
}

TEST(TexturerTest, TruthMeshRendersBackIntoAHeldOutCamera) {
  const Score score = LeaveOneOutScore(SmallScene().frame.mesh, TextureOptions());
  std::printf("truth mesh, graph cut + levelling: PSNR %.2f dB, SSIM %.4f\n", score.psnr,
              score.ssim);
  EXPECT_GE(score.psnr, 28.0);
}

TEST(TexturerTest, HullMeshBeatsTheBaselinesAndLevellingHelps) {
  const mesh::Mesh& hull = SmallScene().hull;
  const Score full = LeaveOneOutScore(hull, TextureOptions());
  TextureOptions no_leveling;
  no_leveling.seam_leveling = false;
  const Score unlevelled = LeaveOneOutScore(hull, no_leveling);
  TextureOptions best_view;
  best_view.selection = Selection::kBestView;
  best_view.seam_leveling = false;
  const Score naive = LeaveOneOutScore(hull, best_view);
  TextureOptions vertex;
  vertex.mode = Mode::kVertex;
  const Score averaged = LeaveOneOutScore(hull, vertex);
  std::printf(
      "hull mesh PSNR / SSIM: graph cut + levelling %.2f / %.4f, graph cut %.2f / %.4f, "
      "best view %.2f / %.4f, vertex average %.2f / %.4f\n",
      full.psnr, full.ssim, unlevelled.psnr, unlevelled.ssim, naive.psnr, naive.ssim,
      averaged.psnr, averaged.ssim);
  EXPECT_GE(full.psnr, 24.0);
  EXPECT_GT(full.psnr, naive.psnr);
  EXPECT_GT(full.psnr, averaged.psnr);
  EXPECT_GT(full.psnr, unlevelled.psnr);
}

TEST(TexturerTest, SplattedVisibilityColoursLikeTheRasterizedOne) {
  // Vertex mode tests visibility against the hull's vertices splatted into
  // its depth buffers; rasterizing the triangles instead is the reference.
  const Scene& s = SmallScene();
  TextureOptions splat;
  splat.mode = Mode::kVertex;
  TextureOptions raster = splat;
  raster.splat_visibility = false;
  const TextureResult splatted =
      Texturer(s.rig, splat).Texture(s.hull, s.frame.images, s.frame.masks);
  const TextureResult rasterized =
      Texturer(s.rig, raster).Texture(s.hull, s.frame.images, s.frame.masks);
  EXPECT_EQ(splatted.summary.splatted_views, s.rig.size());
  EXPECT_EQ(rasterized.summary.splatted_views, 0);
  // Per vertex: the colours differ only where a camera's visibility does.
  ASSERT_EQ(splatted.mesh.colors.size(), rasterized.mesh.colors.size());
  double difference = 0;
  for (size_t v = 0; v < splatted.mesh.colors.size(); ++v)
    difference += (splatted.mesh.colors[v] - rasterized.mesh.colors[v]).norm();
  difference *= 255.0 / splatted.mesh.colors.size();
  const Score a = LeaveOneOutScore(s.hull, splat), b = LeaveOneOutScore(s.hull, raster);
  std::printf(
      "vertex colours, splatted / rasterized visibility: PSNR %.2f / %.2f dB, SSIM %.4f "
      "/ %.4f, mean colour difference %.2f levels\n",
      a.psnr, b.psnr, a.ssim, b.ssim, difference);
  EXPECT_GE(a.psnr, b.psnr - 0.1);
  EXPECT_GE(a.ssim, b.ssim - 0.002);

  // A mesh too coarse for points (edges longer than a buffer pixel) is
  // rasterized: the hull at 8 cm, whose edges project to 1-2 buffer pixels.
  hull::HullOptions coarse_options;
  coarse_options.voxel_size = 0.08;
  const mesh::Mesh coarse =
      hull::ComputeVisualHull(s.rig, s.frame.masks, coarse_options).mesh;
  EXPECT_EQ(Texturer(s.rig, splat)
                .Texture(coarse, s.frame.images, s.frame.masks)
                .summary.splatted_views,
            0);
}

TEST(TexturerTest, EveryTriangleIsColouredAndTheAtlasIsOnePage) {
  const Scene& s = SmallScene();
  const Texturer texturer(s.rig, TextureOptions());
  const TextureResult r = texturer.Texture(s.hull, s.frame.images, s.frame.masks);
  ASSERT_TRUE(r.mesh.has_texture());
  EXPECT_EQ(r.mesh.corner_uvs.size(), 3 * s.hull.triangles.size());
  for (const Eigen::Vector2f& uv : r.mesh.corner_uvs) {
    ASSERT_GE(uv.minCoeff(), 0.0f);
    ASSERT_LE(uv.maxCoeff(), 1.0f);
  }
  EXPECT_LE(r.summary.atlas_width, 4096);
  EXPECT_LE(r.summary.atlas_height, 4096);
  EXPECT_EQ(r.summary.atlas_scale, 1.0);
  // The soles and the surfaces facing the floor: cameras 2.2-2.5 m high
  // see neither (measured: 16% of this hull's triangles, 10% of the truth
  // mesh's). They are coloured from their neighbours: each such triangle's
  // texel is close to the mean of the seen triangles around it.
  EXPECT_GT(r.summary.unseen_triangles, 0);
  EXPECT_LT(r.summary.unseen_share(), 0.2);
  auto texel = [&](int f) {
    const Eigen::Vector2f uv = (r.mesh.corner_uvs[3 * f] + r.mesh.corner_uvs[3 * f + 1] +
                                r.mesh.corner_uvs[3 * f + 2]) /
                               3.0f;
    const cv::Vec3b t =
        r.mesh.texture.at<cv::Vec3b>(static_cast<int>(uv.y() * r.mesh.texture.rows),
                                     static_cast<int>(uv.x() * r.mesh.texture.cols));
    return Eigen::Vector3f(t[0], t[1], t[2]);
  };
  std::vector<std::vector<int>> by_vertex(r.mesh.num_vertices());
  for (int f = 0; f < r.mesh.num_triangles(); ++f) {
    for (int k = 0; k < 3; ++k) by_vertex[r.mesh.triangles[f][k]].push_back(f);
  }
  double error = 0;
  int compared = 0;
  for (int f = 0; f < r.mesh.num_triangles(); ++f) {
    if (r.labels[f] >= 0) continue;
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    int n = 0;
    for (int k = 0; k < 3; ++k) {
      for (int g : by_vertex[r.mesh.triangles[f][k]]) {
        if (r.labels[g] >= 0) {
          sum += texel(g);
          ++n;
        }
      }
    }
    if (n == 0) continue;
    error += (texel(f) - sum / n).norm();
    ++compared;
  }
  ASSERT_GT(compared, 100);
  // Measured: 9.2 levels on average (the seen neighbours vary among
  // themselves by about as much).
  EXPECT_LT(error / compared, 20.0);
  std::printf("%s\n", r.summary.ToString().c_str());
}

TEST(TexturerTest, BadInputGivesDefinedResults) {
  const Scene& s = SmallScene();
  const Texturer texturer(s.rig, TextureOptions());
  // Wrong number of images, wrong image size.
  EXPECT_THROW(texturer.Texture(s.hull, {s.frame.images[0]}), InputError);
  std::vector<cv::Mat> small = s.frame.images;
  small[2] = cv::Mat(10, 10, CV_8UC3);
  EXPECT_THROW(texturer.Texture(s.hull, small), InputError);
  // A missing camera is left out and reported.
  std::vector<cv::Mat> missing = s.frame.images;
  missing[4] = cv::Mat();
  const TextureResult without = texturer.Texture(s.hull, missing, s.frame.masks);
  ASSERT_EQ(without.summary.cameras_missing.size(), 1u);
  EXPECT_EQ(without.summary.cameras_missing[0], s.rig.cameras[4].name);
  EXPECT_EQ(without.summary.triangles_per_camera[4], 0);
  EXPECT_FALSE(without.summary.warnings.empty());
  // An open mesh with zero-area triangles: every triangle still gets UVs.
  mesh::Mesh open = s.hull;
  open.triangles.resize(open.triangles.size() / 2);
  open.triangles.push_back({0, 0, 1});
  open.triangles.push_back({5, 6, 5});
  const TextureResult cut = texturer.Texture(open, s.frame.images);
  EXPECT_EQ(cut.mesh.corner_uvs.size(), 3 * open.triangles.size());
  EXPECT_EQ(cut.summary.degenerate_triangles, 2);
  // A mesh no camera sees (far behind every camera): flat colour, a warning.
  mesh::Mesh away = s.hull;
  for (auto& p : away.positions) p += Eigen::Vector3f(0, 0, 100);
  const TextureResult unseen = texturer.Texture(away, s.frame.images);
  EXPECT_EQ(unseen.summary.unseen_triangles, away.num_triangles());
  EXPECT_FALSE(unseen.summary.warnings.empty());
  // An atlas too small for the charts: scaled down, said so.
  TextureOptions tiny_atlas;
  tiny_atlas.atlas_max_size = 256;
  const TextureResult scaled =
      Texturer(s.rig, tiny_atlas).Texture(s.hull, s.frame.images);
  EXPECT_LE(scaled.summary.atlas_width, 256);
  EXPECT_LE(scaled.summary.atlas_height, 256);
  EXPECT_LT(scaled.summary.atlas_scale, 1.0);
  EXPECT_FALSE(scaled.summary.warnings.empty());
  // Bad options name the field.
  TextureOptions bad;
  bad.min_cos = 2;
  try {
    bad.Check();
    ADD_FAILURE() << "min_cos = 2 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("min_cos"), std::string::npos);
  }
}

}  // namespace
}  // namespace studio4d::texture

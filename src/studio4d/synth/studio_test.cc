// Tests of the synthetic studio against its own ground truth: masks are the
// rendered actor pixels, visible truth vertices project into the masks, board
// corners land where a sub-pixel detector finds them, truth meshes are closed,
// and the capture on disk is complete and refuses bad output folders.
#include "studio4d/synth/studio.h"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/mesh/ply.h"
#include "studio4d/mesh/topology.h"

namespace fs = std::filesystem;

namespace studio4d::synth {
namespace {

SynthOptions Tiny() {
  SynthOptions options;
  options.preset = Preset::kTiny;
  options.frames = 2;
  options.calibration_frames = 4;
  options.background_frames = 2;
  return options;
}

TEST(SyntheticStudio, RigsFollowTheReferenceStudio) {
  const core::Rig studio = MakeStudioRig(Preset::kStudio, 1);
  ASSERT_EQ(studio.size(), 13);
  for (int i = 0; i < 12; ++i) {
    const core::Camera& c = studio.cameras[i];
    EXPECT_EQ(c.width, 1624);
    EXPECT_EQ(c.height, 1236);
    const Eigen::Vector3d centre = c.CentreInWorld();
    EXPECT_NEAR(centre.head<2>().norm(), 2.5, 0.05);  // ring of 5 m diameter
    EXPECT_GE(centre.z(), 2.15);
    EXPECT_LE(centre.z(), 2.55);
    EXPECT_LE(c.dist[0], -0.2);  // wide-angle barrel distortion
    EXPECT_GE(c.dist[0], -0.3);
    EXPECT_TRUE(c.Sees({0, 0, 1.0}));  // aimed at the capture volume
  }
  EXPECT_GT(studio.cameras[12].CentreInWorld().z(), 2.8);  // the top camera
  EXPECT_TRUE(studio.cameras[12].Sees({0, 0, 0}));
  EXPECT_EQ(MakeStudioRig(Preset::kSmall, 1).cameras[3].width, 406);
  const int tiny = MakeStudioRig(Preset::kTiny, 1).size();
  EXPECT_GE(tiny, 4);
  EXPECT_LE(tiny, 6);
  // Seeded: the same seed gives the same rig, another seed another one.
  EXPECT_EQ(MakeStudioRig(Preset::kSmall, 7).cameras[5].K,
            MakeStudioRig(Preset::kSmall, 7).cameras[5].K);
  EXPECT_NE(MakeStudioRig(Preset::kSmall, 7).cameras[5].K,
            MakeStudioRig(Preset::kSmall, 8).cameras[5].K);
}

TEST(SyntheticStudio, VisibleTruthVerticesProjectInsideTheTruthMasks) {
  SynthOptions options = Tiny();
  options.preset = Preset::kSmall;
  const SyntheticStudio studio(options);
  const FrameImages frame = studio.RenderFrame(3);
  EXPECT_TRUE(mesh::AnalyzeTopology(frame.mesh).IsClosedManifold());
  for (int c = 0; c < studio.num_cameras(); ++c) {
    const core::Camera& camera = studio.rig().cameras[c];
    const render::Rasterizer rasterizer(camera);
    render::RenderOptions ro;
    ro.shade = false;
    const render::RenderResult depth = rasterizer.Render(frame.mesh, ro);
    // The truth mask is exactly the rendered actor.
    cv::Mat diff;
    cv::compare(depth.Mask(), frame.masks[c], diff, cv::CMP_NE);
    EXPECT_EQ(cv::countNonZero(diff), 0);
    EXPECT_GT(cv::countNonZero(frame.masks[c]), 500) << camera.name;
    // Vertices in front (depth test with a 1 cm tolerance) land in the mask,
    // grown by one pixel for vertices on the silhouette between pixel centres.
    cv::Mat grown;
    cv::dilate(frame.masks[c], grown, cv::Mat::ones(3, 3, CV_8U));
    int visible = 0, outside = 0;
    for (const auto& p : frame.mesh.positions) {
      Eigen::Vector2d pixel;
      if (!camera.Project(p.cast<double>(), &pixel) || !camera.InImage(pixel)) continue;
      const int x = int(std::lround(pixel.x())), y = int(std::lround(pixel.y()));
      if (x < 0 || y < 0 || x >= camera.width || y >= camera.height) continue;
      const double z = camera.CamFromWorld(p.cast<double>()).z();
      if (z > depth.depth.at<float>(y, x) + 0.01) continue;
      ++visible;
      outside += grown.at<uint8_t>(y, x) == 0;
    }
    EXPECT_GT(visible, 100) << camera.name;
    EXPECT_EQ(outside, 0) << camera.name;
  }
}

TEST(SyntheticStudio, BoardCornersMatchASubPixelDetectorWithinAThirdOfAPixel) {
  SynthOptions options;
  options.preset = Preset::kSmall;
  options.frames = 1;
  options.calibration_frames = 8;
  const SyntheticStudio studio(options);
  const capture::BoardSpec& board = studio.options().board;
  int detections = 0;
  double sum_sq = 0, worst = 0;
  int corners = 0;
  for (int i = 0; i < static_cast<int>(studio.board_poses().size()); ++i) {
    for (int c = 0; c < studio.num_cameras(); ++c) {
      // Only views where the printed face is turned to the camera (< 60
      // degrees) and every corner is in the image: this tests the renderer,
      // not the detector's reach.
      const core::Camera& cam = studio.rig().cameras[c];
      const BoardPose& pose = studio.board_poses()[i];
      const Eigen::Vector3d to_camera = (cam.CentreInWorld() - pose.t).normalized();
      bool in_view = pose.R.col(2).dot(to_camera) > 0.5;
      for (int r = 0; r < board.rows && in_view; ++r) {
        for (int k = 0; k < board.cols && in_view; ++k)
          in_view = cam.Sees(pose.Corner(board, k, r));
      }
      if (!in_view) continue;
      const cv::Mat image = studio.RenderCalibration(c, i);
      cv::Mat gray;
      cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
      std::vector<cv::Point2f> found;
      if (!cv::findChessboardCorners(
              gray, cv::Size(board.cols, board.rows), found,
              cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
        continue;
      }
      cv::cornerSubPix(
          gray, found, cv::Size(3, 3), cv::Size(-1, -1),
          cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-3));
      ++detections;
      const core::Camera& camera = studio.rig().cameras[c];
      for (const cv::Point2f& f : found) {
        // The nearest projected true corner (the detector's order is its own).
        double best = 1e9;
        for (int r = 0; r < board.rows; ++r) {
          for (int k = 0; k < board.cols; ++k) {
            Eigen::Vector2d pixel;
            ASSERT_TRUE(
                camera.Project(studio.board_poses()[i].Corner(board, k, r), &pixel));
            best = std::min(best, (pixel - Eigen::Vector2d(f.x, f.y)).norm());
          }
        }
        sum_sq += best * best;
        worst = std::max(worst, best);
        ++corners;
      }
    }
  }
  EXPECT_GE(detections, 8);
  const double rms = std::sqrt(sum_sq / corners);
  RecordProperty("corner_rms_px", std::to_string(rms));
  RecordProperty("corner_max_px", std::to_string(worst));
  EXPECT_LT(rms, 0.3);
  std::printf("board corners: %d detections, rms %.3f px, max %.3f px\n", detections, rms,
              worst);
}

TEST(SyntheticStudio, TheTakeDiffersFromTheBackgroundOnlyAroundTheActor) {
  const SyntheticStudio studio(Tiny());
  const FrameImages frame = studio.RenderFrame(0);
  for (int c = 0; c < studio.num_cameras(); ++c) {
    const cv::Mat background = studio.RenderBackground(c, 0);
    cv::Mat diff, gray;
    cv::absdiff(frame.images[c], background, diff);
    cv::cvtColor(diff, gray, cv::COLOR_BGR2GRAY);
    cv::Mat outside;
    cv::dilate(frame.masks[c], outside, cv::Mat::ones(5, 5, CV_8U));
    const double inside_mean = cv::mean(gray, frame.masks[c])[0];
    const double outside_mean = cv::mean(gray, ~outside)[0];
    EXPECT_GT(inside_mean, 3 * outside_mean) << c;  // the actor stands out...
    EXPECT_GT(outside_mean, 0.5) << c;  // ...over noise, gain change and shadows
  }
  // Background frames differ from each other (independent noise) but only by noise.
  cv::Mat a = studio.RenderBackground(0, 0), b = studio.RenderBackground(0, 1), d;
  cv::absdiff(a, b, d);
  EXPECT_GT(cv::mean(d)[1], 0.5);
  EXPECT_LT(cv::mean(d)[1], 6.0);
}

TEST(SyntheticStudio, WritesACompleteCaptureAndIsDeterministic) {
  const core::TempDir dir;
  const fs::path out = dir.path() / "capture";
  const SyntheticStudio studio(Tiny());
  studio.WriteCapture(out);
  const capture::CaptureInfo info = capture::OpenCapture(out);
  EXPECT_EQ(info.num_cameras(), studio.num_cameras());
  EXPECT_EQ(info.frame_indices.size(), 2u);
  EXPECT_EQ(info.background_indices.size(), 2u);
  EXPECT_EQ(info.calibration_indices.size(), 4u);
  EXPECT_TRUE(info.has_truth);
  const core::Rig truth = core::ReadCalibJson(info.TruthCalibPath());
  EXPECT_EQ(truth.cameras[1].K, studio.rig().cameras[1].K);
  const mesh::Mesh m = mesh::ReadPly(info.TruthMeshPath(1));
  EXPECT_TRUE(mesh::AnalyzeTopology(m).IsClosedManifold());
  // The same seed again gives the same pixels.
  const cv::Mat again = studio.RenderFrame(1).images[2];
  cv::Mat diff;
  cv::absdiff(capture::ReadFrame(info, 2, 1), again, diff);
  EXPECT_EQ(cv::countNonZero(diff.reshape(1)), 0);
  // A folder that exists and is not a capture is refused and left as it was.
  const fs::path other = dir.path() / "other";
  core::WriteFileAtomic(other / "keep.txt", "mine");
  core::ExpectInputError([&] { studio.WriteCapture(other); }, "not a capture folder");
  EXPECT_EQ(core::ReadTextFile(other / "keep.txt"), "mine");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) entries += e.is_directory();
  EXPECT_EQ(entries, 2);  // capture and other: no partial folder left
}

TEST(SyntheticStudio, BayerCapturesDebayerToTheColourImage) {
  const core::TempDir dir;
  SynthOptions options = Tiny();
  options.frames = 1;
  options.format = ImageFormat::kBayerPng;
  const SyntheticStudio studio(options);
  studio.WriteCapture(dir.path() / "raw");
  const capture::CaptureInfo info = capture::OpenCapture(dir.path() / "raw");
  EXPECT_EQ(info.bayer, capture::Bayer::kRGGB);
  const cv::Mat debayered = capture::ReadFrame(info, 0, 0);
  const cv::Mat colour = studio.RenderFrame(0).images[0];
  cv::Mat diff;
  cv::absdiff(debayered, colour, diff);
  EXPECT_LT(cv::mean(diff)[1], 4.0);  // interpolation error on a noisy image
}

TEST(SyntheticStudio, BadOptionsAreRefused) {
  SynthOptions options;
  options.frames = 0;
  EXPECT_THROW(options.Check(), Error);
  EXPECT_THROW(ParsePreset("huge"), InputError);
  EXPECT_THROW(ParseImageFormat("gif"), InputError);
}

}  // namespace
}  // namespace studio4d::synth

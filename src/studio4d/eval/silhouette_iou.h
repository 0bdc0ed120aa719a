// How well a surface explains the silhouettes it was built from: the mesh's
// coverage, rendered into every camera (lens distortion included), against
// each camera's mask, as intersection over union. A visual hull agrees with
// its own masks almost exactly; smoothing or decimation that strays from the
// silhouette cones shows here first.
#pragma once

#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "studio4d/core/rig.h"
#include "studio4d/mesh/mesh.h"

namespace studio4d::eval {

class SilhouetteScorer {
 public:
  // Precomputes each camera's rasterizer (once per rig).
  explicit SilhouetteScorer(const core::Rig& rig);
  ~SilhouetteScorer();

  // Per camera: IoU of the mesh's coverage and masks[c] (> 127); -1 where
  // the mask is empty (missing) or both are empty. InputError on a mask of
  // the wrong size.
  std::vector<double> Score(const mesh::Mesh& mesh,
                            const std::vector<cv::Mat>& masks) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The mean of the scores that are not -1 (-1 when none).
double MeanIoU(const std::vector<double>& scores);

}  // namespace studio4d::eval

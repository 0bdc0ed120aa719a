// Rendered silhouettes against masks (see silhouette_iou.h).
#include "studio4d/eval/silhouette_iou.h"

#include <tbb/parallel_for.h>
#include <opencv2/core.hpp>

#include "studio4d/core/error.h"
#include "studio4d/render/rasterizer.h"

namespace studio4d::eval {

struct SilhouetteScorer::Impl {
  core::Rig rig;
  std::vector<std::unique_ptr<render::Rasterizer>> rasterizers;
};

SilhouetteScorer::SilhouetteScorer(const core::Rig& rig)
    : impl_(std::make_unique<Impl>()) {
  impl_->rig = rig;
  impl_->rasterizers.resize(rig.size());
  tbb::parallel_for(0, rig.size(), [&](int c) {
    impl_->rasterizers[c] = std::make_unique<render::Rasterizer>(rig.cameras[c]);
  });
}

SilhouetteScorer::~SilhouetteScorer() = default;

std::vector<double> SilhouetteScorer::Score(const mesh::Mesh& mesh,
                                            const std::vector<cv::Mat>& masks) const {
  const int nc = impl_->rig.size();
  if (static_cast<int>(masks.size()) != nc) {
    ThrowInputError("silhouette score: {} masks for a rig of {} cameras", masks.size(),
                    nc);
  }
  for (int c = 0; c < nc; ++c) {
    const core::Camera& camera = impl_->rig.cameras[c];
    if (!masks[c].empty() &&
        (masks[c].type() != CV_8UC1 || masks[c].cols != camera.width ||
         masks[c].rows != camera.height)) {
      ThrowInputError(
          "silhouette score: the mask of camera '{}' is {}x{}, expected {}x{} 8-bit",
          camera.name, masks[c].cols, masks[c].rows, camera.width, camera.height);
    }
  }
  std::vector<double> scores(nc, -1.0);
  tbb::parallel_for(0, nc, [&](int c) {
    if (masks[c].empty()) return;
    render::RenderOptions options;
    options.shade = false;
    options.parallel = false;  // cameras already run in parallel
    const render::RenderResult rendered = impl_->rasterizers[c]->Render(mesh, options);
    cv::Mat covered = rendered.Mask(), wanted, both, either;
    cv::compare(masks[c], 127, wanted, cv::CMP_GT);
    cv::bitwise_and(covered, wanted, both);
    cv::bitwise_or(covered, wanted, either);
    const int unions = cv::countNonZero(either);
    if (unions > 0) scores[c] = static_cast<double>(cv::countNonZero(both)) / unions;
  });
  return scores;
}

double MeanIoU(const std::vector<double>& scores) {
  double sum = 0;
  int n = 0;
  for (double s : scores) {
    if (s < 0) continue;
    sum += s;
    ++n;
  }
  return n > 0 ? sum / n : -1.0;
}

}  // namespace studio4d::eval

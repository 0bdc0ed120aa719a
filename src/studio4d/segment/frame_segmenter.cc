// One frame's masks from all cameras (see frame_segmenter.h).
#include "studio4d/segment/frame_segmenter.h"

#include <tbb/parallel_for.h>

#include "studio4d/core/error.h"
#include "studio4d/core/object_pool.h"

namespace studio4d::segment {

struct FrameSegmenter::Impl {
  std::vector<std::string> cameras;
  std::vector<std::vector<cv::Mat>> backgrounds;
  SegmentOptions options;
  using Set = std::vector<std::unique_ptr<Segmenter>>;
  mutable core::ObjectPool<Set> pool;

  std::unique_ptr<Set> MakeSet() const {
    auto set = std::make_unique<Set>(cameras.size());
    for (size_t c = 0; c < cameras.size(); ++c) {
      try {
        (*set)[c] = MakeSegmenter(backgrounds[c], options);
      } catch (const InputError& e) {
        ThrowInputError("camera {}: {}", cameras[c], e.what());
      }
    }
    return set;
  }
};

FrameSegmenter::FrameSegmenter(std::vector<std::string> cameras,
                               std::vector<std::vector<cv::Mat>> backgrounds,
                               const SegmentOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  S4D_CHECK(backgrounds.size() == cameras.size(),
            "{} cameras have background frames, there are {} cameras", backgrounds.size(),
            cameras.size());
  impl_->cameras = std::move(cameras);
  impl_->backgrounds = std::move(backgrounds);
  impl_->options = options;
  // One set now, so that bad backgrounds fail before the first frame.
  impl_->pool.Release(impl_->MakeSet());
}

FrameSegmenter::~FrameSegmenter() = default;

int FrameSegmenter::num_cameras() const {
  return static_cast<int>(impl_->cameras.size());
}
const std::vector<std::string>& FrameSegmenter::cameras() const { return impl_->cameras; }
const SegmentOptions& FrameSegmenter::options() const { return impl_->options; }

void FrameSegmenter::Reserve(int frames) const {
  impl_->pool.Reserve(frames, [&] { return impl_->MakeSet(); });
}

FrameMasks FrameSegmenter::Segment(const std::vector<cv::Mat>& images,
                                   const Prepare& prepare,
                                   const std::vector<cv::Rect>& regions,
                                   int sample_row_step) const {
  const int nc = num_cameras();
  S4D_CHECK(static_cast<int>(images.size()) == nc, "{} images for {} cameras",
            images.size(), nc);
  S4D_CHECK(regions.empty() || static_cast<int>(regions.size()) == nc,
            "{} regions for {} cameras", regions.size(), nc);
  const core::Borrowed<Impl::Set> borrowed(impl_->pool, [&] { return impl_->MakeSet(); });
  Impl::Set& set = *borrowed;
  FrameMasks out;
  out.masks.resize(nc);
  out.infos.resize(nc);
  const bool prepared = static_cast<bool>(prepare.whole);
  S4D_CHECK(!prepare.fill || prepare.size, "FrameSegmenter: Prepare::fill needs size");
  if (prepared) out.images.resize(nc);
  // A camera's error is kept, not thrown from inside the loop, so that the
  // first camera's error is the one said.
  std::vector<std::string> errors(nc);
  const auto step = [&](const cv::Mat& image) {
    return sample_row_step > 0 ? sample_row_step : SampleRowStep(image.size());
  };
  tbb::parallel_for(0, nc, [&](int c) {
    try {
      const bool within = !regions.empty() && !regions[c].empty();
      if (within && prepare.fill && !images[c].empty()) {
        cv::Mat& image = out.images[c];
        image.create(prepare.size(c), prepare.type ? prepare.type(c) : images[c].type());
        out.masks[c] =
            set[c]->SegmentWithin(image, regions[c], step(image), &out.infos[c],
                                  [&](const cv::Rect& rect, int row_step) {
                                    prepare.fill(c, images[c], rect, row_step, &image);
                                  });
        return;
      }
      const cv::Mat& image =
          prepared ? (out.images[c] = prepare.whole(c, images[c])) : images[c];
      out.masks[c] =
          within ? set[c]->SegmentWithin(image, regions[c], step(image), &out.infos[c])
                 : set[c]->Segment(image, &out.infos[c]);
    } catch (const InputError& e) {
      errors[c] = e.what();
    }
  });
  for (int c = 0; c < nc; ++c) {
    if (!errors[c].empty())
      ThrowInputError("camera {}: {}", impl_->cameras[c], errors[c]);
    out.mean_foreground_fraction += out.infos[c].foreground_fraction / nc;
  }
  return out;
}

}  // namespace studio4d::segment

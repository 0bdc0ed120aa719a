// One frame's masks from all cameras (see frame_segmenter.h).
#include "studio4d/segment/frame_segmenter.h"

#include <mutex>

#include <tbb/parallel_for.h>

#include "studio4d/core/error.h"

namespace studio4d::segment {

struct FrameSegmenter::Impl {
  std::vector<std::string> cameras;
  std::vector<std::vector<cv::Mat>> backgrounds;
  SegmentOptions options;
  using Set = std::vector<std::unique_ptr<Segmenter>>;
  // Idle sets. A pool, not thread-local storage: TBB may run another frame
  // on a thread that waits inside this frame's parallel loop.
  mutable std::mutex mutex;
  mutable std::vector<std::unique_ptr<Set>> idle;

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
  std::unique_ptr<Set> Acquire() const {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!idle.empty()) {
        auto set = std::move(idle.back());
        idle.pop_back();
        return set;
      }
    }
    return MakeSet();
  }
  void Release(std::unique_ptr<Set> set) const {
    std::lock_guard<std::mutex> lock(mutex);
    idle.push_back(std::move(set));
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
  impl_->idle.push_back(impl_->MakeSet());
}

FrameSegmenter::~FrameSegmenter() = default;

int FrameSegmenter::num_cameras() const {
  return static_cast<int>(impl_->cameras.size());
}
const std::vector<std::string>& FrameSegmenter::cameras() const { return impl_->cameras; }
const SegmentOptions& FrameSegmenter::options() const { return impl_->options; }

FrameMasks FrameSegmenter::Segment(const std::vector<cv::Mat>& images,
                                   const Prepare& prepare) const {
  const int nc = num_cameras();
  S4D_CHECK(static_cast<int>(images.size()) == nc, "{} images for {} cameras",
            images.size(), nc);
  struct Borrowed {
    const Impl* impl;
    std::unique_ptr<Impl::Set> set;
    ~Borrowed() { impl->Release(std::move(set)); }
  } borrowed{impl_.get(), impl_->Acquire()};
  Impl::Set& set = *borrowed.set;
  FrameMasks out;
  out.masks.resize(nc);
  out.infos.resize(nc);
  if (prepare) out.images.resize(nc);
  // A camera's error is kept, not thrown from inside the loop, so that the
  // first camera's error is the one said.
  std::vector<std::string> errors(nc);
  tbb::parallel_for(0, nc, [&](int c) {
    try {
      const cv::Mat& image =
          prepare ? (out.images[c] = prepare(c, images[c])) : images[c];
      out.masks[c] = set[c]->Segment(image, &out.infos[c]);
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

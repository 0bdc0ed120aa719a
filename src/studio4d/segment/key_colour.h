// Segmentation against a known background colour, for captures without
// background plates: a chroma key for green or blue screens, and a
// threshold for objects on a black background (turntable and multi-view data
// sets such as Middlebury's temple). Both decide each pixel on its own colour
// only, so they need no background frames; the mask cleaning of morphology.h
// follows as for every method (segmenter.h).
#pragma once

#include <opencv2/core/mat.hpp>

namespace studio4d::segment {

enum class KeyColour { kGreen, kBlue };

struct ChromaOptions {
  // The screen's colour.
  KeyColour key = KeyColour::kGreen;
  // A pixel is screen when its key channel is at least this many times each
  // of the other two. A ratio, not a difference, so the screen's shadows
  // (darker, same hue) stay screen. 1.3 keeps skin, grey and white clothes
  // foreground on a green screen; garments of the key colour are lost, as
  // with every chroma key.
  double ratio = 1.3;
  // ...and its key channel is at least this bright (grey levels): near black
  // the hue is noise, so dark pixels are foreground.
  int min_level = 24;
  void Check() const;
};

struct DarkOptions {
  // Foreground: the brightest channel of a pixel is above this (grey levels).
  // 0 picks it per image from the histogram of the brightest channel: the
  // deepest valley between the background's peak and Otsu's threshold,
  // clamped to [min_auto, max_auto]. A black cloth's folds catch some light
  // and a fixed low threshold takes them for the object; Otsu alone cuts
  // through the object's shadowed faces.
  int threshold = 0;
  int min_auto = 16;
  int max_auto = 160;
  void Check() const;
};

// Raw masks (CV_8UC1 0/255) of a BGR 8-bit image.
cv::Mat ChromaKeyMask(const cv::Mat& bgr, const ChromaOptions& options);
// *threshold_used (if given) receives the threshold applied.
cv::Mat DarkBackgroundMask(const cv::Mat& bgr, const DarkOptions& options,
                           int* threshold_used = nullptr);

}  // namespace studio4d::segment

// Image quality figures for texturing: PSNR and SSIM between two BGR 8-bit
// images over the pixels of a mask, and the leave-one-out protocol the tests,
// the demo and the benchmarks quote (texture from all cameras but one, render
// the textured mesh into that one, compare with its photograph).
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

#include "studio4d/core/rig.h"
#include "studio4d/mesh/mesh.h"
#include "studio4d/texture/texturer.h"

namespace studio4d::eval {

// PSNR in dB over the mask's pixels (> 127), all three channels, peak 255.
// +inf for identical images; InputError on mismatched sizes or an empty mask.
double MaskedPsnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);

// Mean SSIM (Wang et al. 2004: 11x11 Gaussian window, sigma 1.5, K1 0.01,
// K2 0.03) of the grey images over the mask's pixels.
double MaskedSsim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);

struct LeaveOneOutResult {
  int camera = -1;
  double psnr_db = 0;
  double ssim = 0;
  texture::TextureSummary summary;
};

// Textures `mesh` with every camera's image but `held_out`'s (masks as for
// Texturer::Texture, may be empty), renders it into camera `held_out`
// unshaded, and compares with images[held_out] over `compare_mask` (e.g. the
// true silhouette; pixels the mesh misses count as black).
LeaveOneOutResult LeaveOneOut(const texture::Texturer& texturer, const mesh::Mesh& mesh,
                              const std::vector<cv::Mat>& images,
                              const std::vector<cv::Mat>& masks, int held_out,
                              const cv::Mat& compare_mask);

}  // namespace studio4d::eval

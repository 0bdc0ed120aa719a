// The fast path of PNG decoding: the kind of PNG that captures hold, inflated
// by ISA-L in one call and unfiltered here.
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

namespace studio4d::core {

// Decodes an 8-bit grey, RGB or RGBA PNG that is not interlaced and has no
// transparency chunk (what OpenCV, libpng's defaults and camera tools write)
// into `image`: grey as one channel, colour as BGR or BGRA, the layout
// DecodeImage gives. The zlib stream is inflated by ISA-L (Intel's Storage
// Acceleration Library) in one call, and the rows are unfiltered here (PNG
// specification, section 9: filter types 0-4). On a 1624x1236 colour frame
// ISA-L's inflate took 7.9 ms against libdeflate's 13.9 and zlib's about 21.
//
// Returns false, with `image` untouched, for every other PNG and for any file
// this path cannot decode whole: another bit depth or colour type, a bad
// CRC, a broken or short zlib stream, data after it, a bad filter byte, an
// unknown critical chunk, a header beyond DecodeImage's limits. The caller
// then decodes with libpng, whose verdict and message on such files stand.
// Pixels, when it returns true, are those libpng gives (core/file_io_test).
bool DecodeCommonPng(const std::string& bytes, cv::Mat* image);

}  // namespace studio4d::core

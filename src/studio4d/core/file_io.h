// File helpers with the project's error contract: reads name the file and the
// problem; writes are atomic (a temporary name in the same folder, then a
// rename), so a failed run never leaves a partial file behind.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

namespace cv {
class Mat;
}

namespace studio4d::core {

// Whole file as bytes; InputError if missing or unreadable.
std::string ReadTextFile(const std::filesystem::path& path);

// Writes `contents` to `path` atomically, creating parent folders.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& contents);

// Calls write(temporary_path), renames it to `path`: a killed process leaves
// the old file or the whole new one; in a core::DurableWrites scope
// (durable_writes.h) it is fsynced first, the folder after, for power cuts.
// The temporary is ".<stem>.tmpXXXXXXXX<ext>" in the same folder. If write
// throws, it is removed and the exception propagates; `path` is untouched.
// For crash tests, STUDIO4D_TEST_KILL_AT_WRITE=N kills the process (SIGKILL)
// at its N-th atomic write, just before the rename.
void WriteAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path&)>& write);

// True for the temporaries of WriteAtomically (left behind by a crash).
bool IsTemporaryPath(const std::filesystem::path& path);

// Reads a colour image (BGR 8-bit, 3 channels). InputError naming the file if it
// is missing, not an image, or truncated.
cv::Mat ReadColorImage(const std::filesystem::path& path);
// Reads an 8-bit single-channel image (masks): InputError as above, and if the
// file holds more than one channel.
cv::Mat ReadGrayImage(const std::filesystem::path& path);
// Reads any 8-bit image and converts it to grey (chessboard detection, masks
// saved in colour): InputError as above.
cv::Mat ReadImageAsGray(const std::filesystem::path& path);
// Decodes an encoded image (PNG, JPEG, PPM, ...) held in memory, keeping its
// channels and depth (as cv::IMREAD_UNCHANGED). InputError naming `source`
// if it is empty, truncated, corrupt, too large or not an image. Nothing is
// printed: PNGs are decoded by libpng here with our own error handler (the
// decoder inside OpenCV prints "libpng error: ..." on stderr first).
cv::Mat DecodeImage(const std::string& bytes, const std::string& source);
// Largest decoded image accepted, in bytes (a corrupt header can claim any size).
inline constexpr double kMaxDecodedImageBytes = 1024.0 * 1024 * 1024;
// Largest width or height of a PNG accepted (libpng's user limits).
inline constexpr uint32_t kMaxPngSide = 1u << 17;
// Writes an image atomically (format from the extension: png, jpg, ppm, ...).
void WriteImage(const std::filesystem::path& path, const cv::Mat& image);

}  // namespace studio4d::core

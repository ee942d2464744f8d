#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace yubi {

// Marker regions (docs/formats.md, cam<N>.regions): for one camera's frame, the pixels of a window
// around every group of pixels the detector found above its threshold, and the background level and
// noise it measured on the whole image. The same detection run on them (BlobDetector::
// DetectWithBackground on an image painted with them) gives the same observations, bit for bit.
struct RegionBox {
  uint16_t x = 0, y = 0;  // top-left pixel
  uint16_t w = 0, h = 0;  // size (at least 1×1)
};

struct RegionFrame {
  int64_t frame = 0;
  float background = 0;  // the detector's measurement of the whole image (DetectionStats)
  float noise = 0;
  int32_t threshold = 0;  // the live threshold: every pixel above it is in a box
  std::vector<RegionBox> boxes;
  std::vector<uint8_t> pixels;  // the boxes' pixels, row by row, one box after the other

  // Paints the boxes into a width×height image (row stride in bytes) and leaves the rest as it is.
  // False when a box lies outside the image or the pixels do not match the boxes.
  bool Paint(uint8_t* image, int width, int height, int stride) const;
  // Sets the boxes' pixels back to `fill` (to reuse an image for the next frame).
  void Clear(uint8_t* image, int width, int height, int stride, uint8_t fill) const;
};

// Appends RegionFrames to a file: a header, then zstd frames of whole records, each flushed whole,
// so that a crash leaves every flushed record readable.
class RegionWriter {
 public:
  // Creates the file; throws InputError naming it.
  RegionWriter(const std::string& path, int width, int height, int margin);
  ~RegionWriter();
  RegionWriter(const RegionWriter&) = delete;
  RegionWriter& operator=(const RegionWriter&) = delete;

  // Appends a record, numbered `frame` (the recording's frame number).
  void Append(const RegionFrame& regions, int64_t frame);
  // Compresses what was appended since the last flush into one zstd frame and writes it. Throws
  // InputError naming the file (disk full, ...).
  void Flush();
  void Close();
  int64_t frames() const { return frames_; }
  int64_t bytes_written() const { return bytes_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::string buf_;
  std::string out_;
  void* cctx_ = nullptr;
  int64_t frames_ = 0;
  int64_t bytes_ = 0;
};

// Reads a regions file record by record. Throws InputError naming the file and the byte offset of
// what is wrong; a file cut short (a crash) ends at its last whole zstd frame when
// allow_incomplete.
class RegionReader {
 public:
  RegionReader(const std::string& path, bool allow_incomplete);
  RegionReader(RegionReader&&) noexcept;
  RegionReader& operator=(RegionReader&&) noexcept;
  ~RegionReader();

  int width() const { return width_; }
  int height() const { return height_; }
  int margin() const { return margin_; }
  const std::string& path() const { return path_; }
  // The next record; false at the end.
  bool Next(RegionFrame* out);

 private:
  bool Refill();
  std::string path_;
  bool allow_incomplete_ = false;
  std::string file_;         // the whole compressed file
  size_t at_ = 0;            // next zstd frame in file_
  std::string chunk_;        // the decompressed zstd frame being read
  size_t chunk_at_ = 0;      // next record in chunk_
  size_t chunk_offset_ = 0;  // file offset of the zstd frame being read
  void* dctx_ = nullptr;
  int width_ = 0, height_ = 0, margin_ = 0;
};

}  // namespace yubi

#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "capture/observation.h"

namespace yubi {

// Finds bright markers in an almost-dark 8-bit image and measures each to a fraction of a pixel.
//   1. A SIMD scan finds rows with pixels above `threshold` and extracts runs of them.
//   2. Runs are joined into blobs (8-connected) with a union-find.
//   3. Each blob's centroid is the intensity-weighted mean of (pixel − local background) over its
//      box grown by `margin` px; the local background is the mean of that box's border.
// Filters: area, roundness, blob count; a per-camera mask ignores static reflections.
struct BlobDetectorOptions {
  int threshold = 40;            // grey level a marker pixel must exceed (absolute)
  int min_contrast = 0;          // >0: the peak must also exceed the local background by this
  float min_area = 2;            // pixels above threshold
  float max_area = 5000;
  float min_roundness = 0.2f;    // minor/major axis; lower is dropped as not a marker
  float merged_roundness = 0.7f; // below this (and not small) a blob is flagged as merged
  float merged_min_area = 12;    // smaller blobs are too few pixels to judge their shape
  // A blob this many times the median area of the frame's blobs, and not quite round, is two
  // markers one behind the other.
  float merged_area_ratio = 1.7f;
  float merged_area_roundness = 0.9f;
  int max_blobs = 128;           // more are dropped (largest kept), and counted
  int max_runs = 20000;          // bound on work for a frame full of light
  int margin = 2;                // px around a blob's box for the weighted centroid
  bool split_merged = true;      // report a merged blob as the two markers it most likely is
  // Names the first option out of range, or returns "".
  std::string Check() const;
};

// A mask of image regions to ignore (static reflections). 0 = ignore, nonzero = use.
class BlobMask {
 public:
  BlobMask() = default;
  BlobMask(int width, int height) : width_(width), height_(height), data_(size_t(width) * height, 1) {}
  bool empty() const { return data_.empty(); }
  int width() const { return width_; }
  int height() const { return height_; }
  bool Ignored(float x, float y) const;
  // Marks a disc as ignored.
  void IgnoreDisc(float x, float y, float radius);
  // Learns a mask from blobs seen in frames of an empty volume: every blob, grown by `grow` px.
  void Learn(const std::vector<std::vector<Observation>>& frames_blobs, float grow = 4);
  // PNG: white = use, black = ignore. Throws InputError naming the file.
  void Save(const std::string& path) const;
  static BlobMask Load(const std::string& path);
  const std::vector<uint8_t>& data() const { return data_; }

 private:
  int width_ = 0, height_ = 0;
  std::vector<uint8_t> data_;
};

struct DetectionStats {
  int runs = 0;
  int blobs_found = 0;    // before filters
  int rejected_area = 0;
  int rejected_shape = 0;
  int rejected_mask = 0;
  int rejected_contrast = 0;
  int dropped_over_max = 0;
  bool run_limit_hit = false;  // the frame had more light than max_runs: result is partial
};

// Reusable detector: keeps its scratch buffers between frames (no allocation in steady state).
// One per camera thread; not thread-safe.
class BlobDetector {
 public:
  explicit BlobDetector(BlobDetectorOptions options = {});

  // Detects blobs in `image` (width×height, row stride in bytes). Appends to *out (cleared first).
  void Detect(const uint8_t* image, int width, int height, int stride, std::vector<Observation>* out,
              const BlobMask* mask = nullptr);
  const DetectionStats& stats() const { return stats_; }
  const BlobDetectorOptions& options() const { return o_; }

 private:
  struct Run {
    int y, x0, x1;  // [x0, x1)
    int parent;
  };
  int Find(int i);
  void ScanRows(const uint8_t* image, int width, int height, int stride);

  BlobDetectorOptions o_;
  std::vector<Run> runs_;
  std::vector<int> row_start_;  // index of the first run of each row (size height + 1)
  struct Acc {
    int root;
    int x0, y0, x1, y1;
    int area;
    double sx, sy, sxx, syy, sxy;
  };
  std::vector<Acc> acc_;
  std::vector<int> acc_of_root_;
  std::vector<int> areas_;
  DetectionStats stats_;
};

}  // namespace yubi

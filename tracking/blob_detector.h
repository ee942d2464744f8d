#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "capture/observation.h"
#include "capture/regions.h"

namespace yubi {

// Finds bright markers in an almost-dark 8-bit image and measures each to a fraction of a pixel.
//   1. The threshold: by default it follows the image. The background level and its noise are
//      measured on a sparse grid of pixels (the median grey level, and the spread of the darker
//      half below it, which markers and bright structures do not reach), and a marker pixel must
//      exceed background + max(min_step, noise_k × noise). A fixed threshold stays available.
//   2. A SIMD scan extracts the runs of pixels above the threshold; runs are joined into blobs
//      (8-connected) with a union-find.
//   3. Each blob's centroid is the intensity-weighted mean of (pixel − local background) over its
//      box grown by `margin` px, counting only pixels that stand clearly out of the noise; the
//      local background is a plane fitted to that box's border, so a sloped background does not
//      pull the centroid.
//   4. A blob whose peak does not stand out of its local background by max(min_contrast,
//      contrast_k × noise) is rejected (a faint floor pattern, a glow), as are blobs too large,
//      too small or too elongated to be a marker. Every rejection is counted by reason.
//   5. A saturated blob that holds several separate saturated cores (LEDs or markers whose
//      blooming joined them) is split into one observation per core; an unsaturated one that is
//      elongated, or larger than the frame's markers and not round, is two overlapping markers,
//      split along its major axis.
// A per-camera mask ignores static reflections.
enum class ThresholdMode { kAuto, kFixed };

struct BlobDetectorOptions {
  ThresholdMode threshold_mode = ThresholdMode::kAuto;
  int threshold = 40;    // kFixed: grey level a marker pixel must exceed (absolute)
  int min_step = 32;     // kAuto: the threshold is at least this far above the background
  float noise_k = 8;     // kAuto: ... and at least this many noise σ above it
  int min_contrast = 0;  // a blob's peak must exceed its local background by this, and
  float contrast_k = 6;  // by this many noise σ
  float min_area = 2;    // pixels above threshold
  float max_area = 5000;
  float min_roundness = 0.2f;     // minor/major axis; lower is dropped as not a marker
  float merged_roundness = 0.7f;  // below this (and not small) a blob is flagged as merged
  float merged_min_area = 12;     // smaller blobs are too few pixels to judge their shape
  // A blob this many times the median area of the frame's blobs, and not quite round, is two
  // markers one behind the other.
  float merged_area_ratio = 1.7f;
  float merged_area_roundness = 0.9f;
  int max_blobs = 128;   // more are dropped (largest kept), and counted
  int max_runs = 20000;  // bound on work for a frame full of light
  int margin = 3;        // px around a blob's box for the weighted centroid
  float weight_k = 2;    // centroid weights: only pixels this many noise σ above the background
  bool split_merged = true;  // report a merged blob as the markers it most likely is
  // Names the first option out of range, or returns "".
  std::string Check() const;
  // Sets the threshold from its written form, "auto" or a grey level 0-254 (a config's
  // `detection.threshold`, `yubi detect --threshold`). Returns "" or what is wrong with `text`.
  std::string SetThreshold(const std::string& text);
};

// A mask of image regions to ignore (static reflections). 0 = ignore, nonzero = use.
class BlobMask {
 public:
  BlobMask() = default;
  BlobMask(int width, int height)
      : width_(width), height_(height), data_(size_t(width) * height, 1) {}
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
  int threshold = 0;     // the threshold this frame was detected with
  float background = 0;  // the image's background level and noise σ (grey levels), as measured
  float noise = 0;
  int runs = 0;
  int blobs_found = 0;  // before filters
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
  void Detect(const uint8_t* image, int width, int height, int stride,
              std::vector<Observation>* out, const BlobMask* mask = nullptr);
  // The same with the image's background level and noise given instead of measured (a replay of
  // marker regions: the values the live detection measured on the whole image).
  void DetectWithBackground(const uint8_t* image, int width, int height, int stride,
                            float background, float noise, std::vector<Observation>* out,
                            const BlobMask* mask = nullptr);
  // The marker regions of the last Detect on `image`: the box of every group of pixels above its
  // threshold (every blob found, kept or not), grown by `margin` px and clipped to the image, with
  // their pixels, and the frame's background, noise and threshold. Detection with these options and
  // a margin of at most `margin` on an image painted with them (0 elsewhere), given the background
  // and noise, finds the same observations.
  void ExtractRegions(const uint8_t* image, int width, int height, int stride, int margin,
                      RegionFrame* out) const;
  const DetectionStats& stats() const { return stats_; }
  const BlobDetectorOptions& options() const { return o_; }

 private:
  struct Run {
    int y, x0, x1;  // [x0, x1)
    int parent;
  };
  struct Acc;
  int Find(int i);
  void DetectImpl(const uint8_t* image, int width, int height, int stride, const float* given,
                  std::vector<Observation>* out, const BlobMask* mask);
  void MeasureBackground(const uint8_t* image, int width, int height, int stride);
  void ScanRows(const uint8_t* image, int width, int height, int stride, int threshold);
  // Splits a saturated blob at its separate saturated cores; returns false (nothing appended)
  // when it has one.
  bool SplitAtCores(const uint8_t* image, int width, int height, int stride, const Acc& a,
                    double bg, int peak, const Observation& whole, std::vector<Observation>* out);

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
  struct Core {
    int n;          // saturated pixels
    double sx, sy;  // their sums of x and y
    bool joined;    // no dip between it and a larger core: part of that one
  };
  struct Part {
    double w = 0, wx = 0, wy = 0;
    int n = 0, peak = 0;
  };
  std::vector<int> core_label_, stack_;  // scratch of SplitAtCores
  std::vector<Core> cores_;
  std::vector<size_t> core_order_;
  std::vector<Part> parts_;
  DetectionStats stats_;
};

}  // namespace yubi

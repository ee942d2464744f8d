#pragma once

#include <cstdint>
#include <memory>
#include <vector>

namespace yubi {

struct RegionFrame;  // capture/regions.h

// A marker seen in one image: what detection hands from a camera thread to reconstruction.
struct Observation {
  float x = 0, y = 0;   // sub-pixel centroid (distorted pixels, OpenCV convention)
  float area = 0;       // pixels above threshold
  float peak = 0;       // brightest grey level (background subtracted)
  float roundness = 1;  // minor / major axis of the blob's second moments, 1 = a disc
  uint8_t flags = 0;    // kMerged, kSaturated, kClipped, kSplit
  static constexpr uint8_t kMerged = 1;     // looks like two touching markers
  static constexpr uint8_t kSaturated = 2;  // has pixels at 255
  static constexpr uint8_t kClipped = 4;    // touches the image border
  static constexpr uint8_t kSplit = 8;      // one of the two halves of a merged blob
};

// One camera's result for one frame.
struct CameraResult {
  int camera = 0;
  uint64_t frame_id = 0;  // as delivered by the camera
  int64_t device_timestamp_ns = -1;
  int64_t arrival_ns = 0;    // CLOCK_MONOTONIC at grab
  int64_t processed_ns = 0;  // CLOCK_MONOTONIC when detection finished
  std::vector<Observation> blobs;
  // A copy of the image, when the session records video (from a recycled pool; width×height bytes).
  std::shared_ptr<const std::vector<uint8_t>> image;
  // The marker regions of the frame, when the session records them.
  std::shared_ptr<const RegionFrame> regions;
  int width = 0, height = 0;
};

}  // namespace yubi

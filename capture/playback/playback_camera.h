#pragma once

#include <memory>
#include <vector>

#include "capture/camera.h"
#include "capture/recording.h"

namespace yubi {

struct PlaybackOptions {
  bool paced = true;  // at the recording's pace (by its timestamps); false: as fast as possible
  bool loop = false;  // start again at the end (frame ids keep counting up)
  // Deliver the recorded 2-D observations (blobs.csv) instead of decoding images: frames without
  // pixels, as fast as reading allows.
  bool from_blobs = false;
  // Deliver images painted with the recorded marker regions (cam<N>.regions), with the background
  // and noise the live detection measured: detection on them gives the live observations.
  bool from_regions = false;
  // Threads decoding each image of the video (FFV1 slices in parallel); every camera also decodes
  // on its own thread.
  int decode_threads = 1;

  // Names the first bad field, or "" (util/check.h).
  std::string Check() const {
    return from_blobs && from_regions ? "from_blobs and from_regions exclude each other" : "";
  }
};

// One camera of a recording, replayed: frame ids are the recording's frame numbers, device
// timestamps the recorded ones. Dropped rows are skipped (the ids then jump, as they did live).
// A recording without video delivers no images and ends at once, unless replayed from its blobs.
class PlaybackCamera : public Camera {
 public:
  PlaybackCamera(std::shared_ptr<const RecordingReader> recording, int camera,
                 PlaybackOptions options);

  ~PlaybackCamera() override;

 protected:
  Status DoOpen() override;
  Status DoConfigure(const CameraSettings& settings) override;
  Status DoStart() override;
  GrabStatus DoGrab(int timeout_ms, Frame* frame) override;
  Status DoStop() override;
  void DoClose() override;

 private:
  std::shared_ptr<const RecordingReader> rec_;
  int cam_;
  PlaybackOptions options_;
  std::unique_ptr<RecordingReader::CameraStream> stream_;
  RecordingReader::SharedBlobs blobs_;     // from_blobs
  std::unique_ptr<RegionReader> regions_;  // from_regions
  RegionFrame region_, next_region_;       // the frame painted into image_; the next one read
  bool have_next_region_ = false;
  // The next recorded regions of this row's frame; false when the file has none for it.
  bool RegionsFor(const FrameRow& row);
  std::vector<FrameRow> rows_;  // from_blobs, from_regions: this camera's rows
  size_t next_row_ = 0;
  std::vector<uint8_t> image_;
  std::vector<Observation> empty_;
  int64_t loops_ = 0;
  int64_t start_ns_ = 0;
  int64_t first_ts_ = -1;
};

}  // namespace yubi

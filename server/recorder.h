#pragma once

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "capture/frame_sync.h"
#include "capture/recording.h"
#include "tracking/markers_csv.h"

namespace yubi {

// Records a live session on its own thread: 2-D observations always (blobs.csv), video when asked
// (the frame sets must then carry images), labelled markers (markers.csv). The pipeline hands frame
// sets over without waiting: when the writer falls behind, images are dropped first (those frames
// are marked dropped), then whole sets (counted).
class LiveRecorder {
 public:
  // Creates the recording (throws InputError for an unusable folder).
  LiveRecorder(const std::string& dir, const Rig& rig, double fps, const std::string& marker_set,
               bool video, const std::string& config_path);
  ~LiveRecorder();  // finishes

  // From the pipeline thread. `frame` numbers are the session's; the recording counts from 0.
  void Add(FrameSet&& set, const MarkerFrame& markers);
  // Writes everything queued and finalises the files.
  void Finish();

  const std::string& dir() const { return dir_; }
  int64_t frames() const { return frames_; }
  int64_t dropped_sets() const { return dropped_sets_; }
  int64_t dropped_images() const { return dropped_images_; }
  bool video() const { return video_; }
  // Why the recording stopped by itself ("" while it runs): later sets are not written.
  std::string error() const;

 private:
  struct Item {
    FrameSet set;
    MarkerFrame markers;
  };
  void Run();
  void Write(Item& item);

  std::string dir_;
  bool video_;
  size_t cameras_;
  std::unique_ptr<RecordingWriter> writer_;
  std::unique_ptr<MarkersCsvWriter> markers_;
  mutable std::mutex mu_;
  std::string error_;
  std::condition_variable cv_;
  std::deque<Item> queue_;
  size_t queued_images_ = 0;
  bool stop_ = false;
  bool finished_ = false;
  std::thread thread_;
  int64_t first_frame_ = -1;
  int64_t last_written_ = -1;
  std::atomic<int64_t> frames_{0}, dropped_sets_{0}, dropped_images_{0};
};

}  // namespace yubi

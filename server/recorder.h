#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture/frame_sync.h"
#include "capture/recording.h"
#include "tracking/markers_csv.h"

namespace yubi {

struct LiveRecorderOptions {
  bool video = false;  // the frame sets carry images (the pipeline keeps them)
  VideoCodec codec = VideoCodec::kFfv1;
  bool markers = true;        // markers.csv of the labelled markers handed to Add
  bool overwrite = false;     // write into a non-empty folder
  std::string kind = "live";  // session.yaml source.kind
  std::string config_path;
  // Keep every k-th frame of each camera in the video; 0: decide from a measured encode budget.
  int video_every = 0;
  // The pipeline's CapturePipelineOptions::image_every: the recorder has the cameras copy only the
  // images the video keeps (0 when it does not want any).
  std::shared_ptr<std::atomic<int>> image_every;
  // Marker regions of every frame (cam<N>.regions), extracted by the cameras' detection when the
  // pipeline's CapturePipelineOptions::region_margin is shared here (the recorder sets it).
  std::shared_ptr<std::atomic<int>> region_margin;
  int regions_margin_px = 4;  // px around each blob's box: at least the detection's margin
  size_t queued_images = 8;   // per camera waiting for its encoder; beyond, an image is skipped
  int slice_threads = 2;      // FFV1 slice threads of each camera's encoder
};

// What a recording holds; after Finish() it matches the files (frames.csv, the videos).
struct RecordingSummary {
  struct Camera {
    std::string name;
    int64_t ok = 0;       // frames with 2-D observations
    int64_t dropped = 0;  // frames the camera did not deliver
    int64_t video = 0;    // frames in the video
    int64_t skipped = 0;  // frames the video was to keep but whose image the encoder could not take
    int64_t regions = 0;  // frames with marker regions
  };
  int64_t sets = 0;          // frame sets written
  int64_t dropped_sets = 0;  // frame sets lost because the writer fell far behind (not written)
  bool regions = false;      // the recording has marker regions
  int video_every = 0;       // the videos keep every k-th frame (0: no video)
  double video_hz = 0;       // fps / video_every
  std::string video_budget;  // how video_every was decided
  std::vector<Camera> cameras;
  std::string ToText() const;
};

// Records a live session off the capture's threads: every frame set's rows and 2-D observations
// (frames.csv, blobs.csv) always, at least once a second on disk; video when asked, of every k-th
// frame, k decided before the video starts by encoding a few frames at the priority the encoders
// get (below every other thread), unless given; labelled markers (markers.csv). Add() never waits:
// a set's images go straight to bounded per-camera encoder queues, its rows to the writer thread.
class LiveRecorder {
 public:
  // Creates the recording (throws InputError for an unusable folder).
  LiveRecorder(const std::string& dir, const Rig& rig, double fps, const std::string& marker_set,
               const LiveRecorderOptions& options);
  ~LiveRecorder();  // finishes

  // From the pipeline thread. `frame` numbers are the session's; the recording counts from 0.
  // `markers` may be null (no tracking).
  void Add(FrameSet&& set, const MarkerFrame* markers);
  // Writes everything queued and finalises the files.
  void Finish();

  const std::string& dir() const { return dir_; }
  int64_t frames() const { return frames_; }
  bool video() const { return options_.video; }
  RecordingSummary summary() const;
  // Why the recording stopped by itself ("" while it runs): later sets are not written.
  std::string error() const;

 private:
  enum class VideoState { kProbing, kRunning, kOff };
  struct Item {
    FrameSet set;
    MarkerFrame markers;
    bool has_markers = false;
    std::vector<uint8_t> video;  // per camera: its image went to the encoder
  };
  struct Encoder {
    std::mutex mu;
    std::condition_variable cv;
    std::deque<std::shared_ptr<const std::vector<uint8_t>>> queue;
    bool started = false;  // has had a frame (skips are counted from then on)
    std::thread thread;
  };
  void RunRows();
  void RunEncoder(int camera);
  void RunProbe();
  void Write(Item& item);
  void Fail(const std::string& why);
  void SetGate(int every);

  std::string dir_;
  LiveRecorderOptions options_;
  double fps_;
  size_t cameras_;
  std::unique_ptr<RecordingWriter> writer_;
  std::unique_ptr<MarkersCsvWriter> markers_;

  mutable std::mutex mu_;
  std::string error_;
  std::condition_variable cv_;
  std::deque<Item> queue_;  // the rows thread takes it whole (a swap) so Add never waits long
  bool stop_ = false;
  bool finished_ = false;
  int64_t first_frame_ = -1;
  int64_t regions_since_ns_ = 0;  // when the cameras were asked for marker regions
  int64_t last_added_ = -1;
  std::thread rows_thread_;

  // Video: the state and k are written by the probe, read by Add (under mu_).
  VideoState video_state_ = VideoState::kOff;
  int video_every_ = 0;
  std::string budget_;
  int pending_every_ = 0;  // decided by the probe, for the rows thread to write to session.yaml
  std::shared_ptr<const std::vector<uint8_t>> probe_image_;
  int probe_width_ = 0, probe_height_ = 0;
  std::thread probe_thread_;
  std::vector<std::unique_ptr<Encoder>> encoders_;
  std::atomic<bool> encoders_stop_{false};

  // Counters without a lock: status reads them from the frame loop, and a lock held by a writer
  // thread (of low priority, so often preempted) would stall it.
  struct Counters {
    std::atomic<int64_t> ok{0}, dropped{0}, skipped{0};
  };
  std::vector<std::unique_ptr<Counters>> counters_;
  std::vector<std::string> names_;
  std::atomic<int64_t> frames_{0}, dropped_sets_{0};
  std::atomic<int> video_every_published_{0};
  mutable std::mutex budget_mu_;  // budget_ (taken by the probe once and by summary())
};

}  // namespace yubi

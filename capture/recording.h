#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/observation.h"
#include "capture/regions.h"
#include "capture/video.h"

namespace yubi {

class ThreadPool;

// A recording is a folder (docs/formats.md):
//   session.yaml      format yubi.recording/1; fps; cameras; rig; marker set; complete flag
//   frames.csv        frame,camera,timestamp_ns,status,video     (status: ok | dropped; video: 1
//   when
//                     the frame's image is in the camera's video)
//   blobs.csv         the 2-D observations of every 'ok' frame
//   cam<N>.mkv|.avi   optional: one 8-bit grey video frame per row with video 1 of that camera
//   cam<N>.regions    optional: every ok frame's marker regions (capture/regions.h)
//   ground_truth.csv  synthetic only: frame,timestamp_ns,label,x,y,z,visible_cameras
struct RecordingCamera {
  std::string name;
  int width = 0;
  int height = 0;
  std::string video;    // file name inside the recording; empty when the recording has no video
  std::string regions;  // the marker regions' file inside the recording; empty: none
};

struct SessionInfo {
  double fps = 0;
  std::vector<RecordingCamera> cameras;
  std::optional<Rig> rig;
  std::string marker_set;                     // name of the marker set the subject wore
  std::map<std::string, std::string> source;  // how it was made (e.g. synthetic motion, seed)
  int64_t frames = 0;                         // frame sets in the recording (set when finished)
  bool complete = false;                      // false while being written, or after a crash
  // Which frames the videos keep: every `video_every`-th frame of each camera (1: all; 0: not
  // said, as in older recordings — frames.csv's video column is what counts either way).
  int video_every = 0;

  int FindCamera(const std::string& name) const;
};

struct FrameRow {
  int64_t frame = 0;
  int camera = 0;  // index into SessionInfo::cameras
  int64_t timestamp_ns = 0;
  bool ok = true;     // false: the camera dropped this frame (no image, no observations)
  bool video = true;  // the frame's image is in the camera's video (ok frames only)
};

struct TruthRow {
  int64_t frame = 0;
  int64_t timestamp_ns = 0;
  std::string label;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world, mm
  std::vector<std::string> visible_cameras;
};

struct RecordingWriterOptions {
  bool video = true;
  VideoCodec codec = VideoCodec::kFfv1;
  bool overwrite = false;   // allow writing into a non-empty folder
  bool regions = false;     // cam<N>.regions: every frame's marker regions (WriteRegions)
  int region_margin = 4;    // px around each blob's box the regions hold
  int encoder_threads = 2;  // cameras encoded in parallel by WriteFrameSet
  int slice_threads = 1;    // threads of each camera's FFV1 encoder
  // The video encoders (and their slice threads) run below every other thread of the process, so
  // that encoding only takes time the live capture leaves.
  bool idle_priority = false;

  std::string Check() const;  // names the first bad field, or "" (util/check.h)
};

// Lowers the calling thread below every normal one (SCHED_BATCH at nice 19): it gets the CPU the
// others leave, and a waking capture thread preempts it. Threads it creates inherit that.
void LowerThreadToBackground();
// Lowers the calling thread's nice value to `nice` (a background writer that must keep up).
void LowerThreadPriority(int nice);

// Writes a recording continuously: rows, observations and video packets are flushed at least once a
// second (rows whole, so a crash leaves no cut line), so a crash loses at most the last second.
// session.yaml says complete: false until Finish().
class RecordingWriter {
 public:
  // Creates the folder (refusing a non-empty one unless overwrite) and the files. Throws InputError
  // naming the folder or file when it cannot be written.
  RecordingWriter(const std::string& dir, SessionInfo info, const RecordingWriterOptions& options);
  ~RecordingWriter();

  // One frame set: per camera (in SessionInfo order) its timestamp, whether it was dropped, and
  // (when the recording has video) the image of the frames the video keeps. A frame that is not
  // dropped and has no image is still an ok row (its observations count), without video.
  // Images are width×height bytes with the given stride. Videos of the cameras encode in parallel.
  struct CameraFrame {
    int64_t timestamp_ns = 0;
    const uint8_t* image = nullptr;
    int width = 0;   // the image's size (0: the session's size for that camera); another size
    int height = 0;  // than the session's is refused with the camera named
    int stride = 0;
    bool dropped = false;
    // No image now: it comes through WriteVideo, in frame order; the row says it has video.
    bool video_later = false;
  };
  void WriteFrameSet(int64_t frame, const std::vector<CameraFrame>& frames);
  // Appends one image to a camera's video (for frames written with video_later). Calls for
  // different cameras may come from different threads at once; it flushes that video once a second.
  void WriteVideo(int camera, const uint8_t* image, int stride);
  // Flushes a camera's video when its last flush is a second old (from the thread that writes it).
  void FlushVideoIfDue(int camera);
  int64_t video_frames(int camera) const;
  // Records how the videos are decimated (session.yaml's video_every) and what decided it.
  void SetVideoEvery(int every, const std::string& why);
  // Flushes the files when the last flush is a second old (a writer with nothing to write calls it
  // so that what it wrote before reaches the disk).
  void FlushIfDue();
  void WriteTruth(const std::vector<TruthRow>& rows);
  // 2-D observations of one camera's frame (blobs.csv).
  void WriteBlobs(int64_t frame, int camera, const std::vector<Observation>& blobs);
  // Marker regions of one camera's frame (with options.regions; compressed at each flush).
  void WriteRegions(int64_t frame, int camera, const RegionFrame& regions);
  int64_t region_frames(int camera) const;
  // Finalises videos and files and marks the session complete.
  void Finish();

  const std::string& dir() const { return dir_; }
  const SessionInfo& info() const { return info_; }

 private:
  // A text file appended in whole rows: a row reaches the file only with the flush of its buffer.
  class RowFile {
   public:
    void Open(const std::string& path);
    bool is_open() const { return fd_ >= 0; }
    std::string& buf() { return buf_; }
    void Flush();  // throws InputError naming the file (disk full, ...)
    void Close();
    ~RowFile();

   private:
    std::string path_;
    std::string buf_;
    int fd_ = -1;
  };
  struct Video {
    std::unique_ptr<VideoWriter> writer;
    std::mutex mu;
    int64_t last_flush_ns = 0;
    std::atomic<int64_t> frames{0};  // read without waiting for an encode in progress
  };
  void WriteSessionFile();
  void FlushAll();

  std::string dir_;
  SessionInfo info_;
  RecordingWriterOptions options_;
  RowFile frames_csv_;
  RowFile truth_csv_;
  RowFile blobs_csv_;
  std::vector<std::unique_ptr<Video>> videos_;
  std::vector<std::unique_ptr<RegionWriter>> regions_;
  std::vector<std::unique_ptr<std::atomic<int64_t>>> region_frames_;
  std::unique_ptr<ThreadPool> pool_;
  int64_t last_flush_ns_ = 0;
  bool finished_ = false;
};

// Reads a recording. Open() validates session.yaml, frames.csv and the videos (present, frame
// counts matching the 'ok' rows) and throws InputError naming the camera and the file of what is
// wrong.
class RecordingReader {
 public:
  struct Options {
    // Read what a recording holds when its writer did not finish (after a crash) or its files are
    // damaged (a cut or bad row, a video cut short or with damaged frames): what cannot be read
    // is left out and said (on_skip). Without it such a recording is refused, the file and frame
    // named.
    bool allow_incomplete = false;
    bool check_videos = true;  // count video frames against frames.csv
    // Told each thing an allow_incomplete read leaves out (a row, a video's missing or damaged
    // images), naming the file and frame; empty: written to standard error.
    std::function<void(const std::string&)> on_skip;
  };
  static RecordingReader Open(const std::string& dir, const Options& options);
  static RecordingReader Open(const std::string& dir) { return Open(dir, Options()); }

  const std::string& dir() const { return dir_; }
  const SessionInfo& info() const { return info_; }
  // All rows of frames.csv in file order. An incomplete recording's rows whose image did not reach
  // the video before the crash say video false.
  const std::vector<FrameRow>& rows() const { return rows_; }
  // Number of frame sets (highest frame number + 1).
  int64_t frame_count() const { return frame_count_; }
  bool has_video() const;
  // Every ok row has its image in the video (no decimation, nothing skipped).
  bool video_complete() const;
  bool has_truth() const;
  bool has_blobs() const;
  // Every camera has marker regions (cam<N>.regions).
  bool has_regions() const;
  // A camera's marker regions, record by record (throws InputError naming the file; a file cut by
  // a crash is read to its last whole flush when the recording is read with allow_incomplete).
  RegionReader OpenRegions(int camera) const;
  // blobs.csv: [frame][camera] → observations. Throws if the recording has none.
  using Blobs = std::vector<std::vector<std::vector<Observation>>>;
  Blobs ReadBlobs() const;
  // The same, read once and shared by every caller (replaying cameras).
  using SharedBlobs = std::shared_ptr<const Blobs>;
  SharedBlobs ReadBlobsShared() const;

  // Ground truth, grouped by frame (index = frame number). Throws if the recording has none.
  std::vector<std::vector<TruthRow>> ReadTruth() const;

  // Sequential reader of one camera's images, in frame order; dropped frames have no image.
  class CameraStream {
   public:
    // Next row of this camera; when it has an image and `image` is given, decodes it (width×height
    // bytes). A row whose image is not in the video comes out with ok false: a stream of images
    // has nothing for it (its observations are in blobs.csv).
    bool Next(FrameRow* row, std::vector<uint8_t>* image);

   private:
    friend class RecordingReader;
    std::vector<FrameRow> rows_;
    size_t next_ = 0;
    std::unique_ptr<VideoReader> video_;
    std::string video_path_;
    std::string camera_name_;
    bool complete_ = true;
    Options options_;
    void Skip(const std::string& what) const;
  };
  // `threads` > 1 decodes each image's slices in parallel.
  CameraStream OpenCamera(int camera, int threads = 1) const;

 private:
  std::string dir_;
  SessionInfo info_;
  std::vector<FrameRow> rows_;
  int64_t frame_count_ = 0;
  Options options_;
  void Skip(const std::string& what) const;
  struct BlobsCache {
    std::mutex mu;
    SharedBlobs blobs;
  };
  std::shared_ptr<BlobsCache> blobs_cache_ = std::make_shared<BlobsCache>();
};

SessionInfo ParseSessionInfo(const YamlNode& node);
std::string SessionInfoToYaml(const SessionInfo& info);

}  // namespace yubi

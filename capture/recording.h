#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/observation.h"
#include "capture/video.h"

namespace yubi {

class ThreadPool;

// A recording is a folder (docs/formats.md):
//   session.yaml      format yubi.recording/1; fps; cameras; rig; marker set; complete flag
//   frames.csv        frame,camera,timestamp_ns,status           (status: ok | dropped)
//   cam<N>.mkv|.avi   optional: one 8-bit grey video frame per 'ok' row of that camera
//   ground_truth.csv  synthetic only: frame,timestamp_ns,label,x,y,z,visible_cameras
struct RecordingCamera {
  std::string name;
  int width = 0;
  int height = 0;
  std::string video;  // file name inside the recording; empty when the recording has no video
};

struct SessionInfo {
  double fps = 0;
  std::vector<RecordingCamera> cameras;
  std::optional<Rig> rig;
  std::string marker_set;                     // name of the marker set the subject wore
  std::map<std::string, std::string> source;  // how it was made (e.g. synthetic motion, seed)
  int64_t frames = 0;     // frame sets in the recording (set when finished)
  bool complete = false;  // false while being written, or after a crash

  int FindCamera(const std::string& name) const;
};

struct FrameRow {
  int64_t frame = 0;
  int camera = 0;  // index into SessionInfo::cameras
  int64_t timestamp_ns = 0;
  bool ok = true;  // false: the camera dropped this frame (no image)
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
  bool overwrite = false;  // allow writing into a non-empty folder
  int encoder_threads = 2;
};

// Writes a recording continuously: rows and video packets are flushed about once a second, so a
// crash loses at most the last second. session.yaml says complete: false until Finish().
class RecordingWriter {
 public:
  // Creates the folder (refusing a non-empty one unless overwrite) and the files. Throws InputError
  // naming the folder or file when it cannot be written.
  RecordingWriter(const std::string& dir, SessionInfo info, const RecordingWriterOptions& options);
  ~RecordingWriter();

  // One frame set: per camera (in SessionInfo order) its timestamp, whether it was dropped, and
  // (when the recording has video) the image of every frame that was not dropped.
  // Images are width×height bytes with the given stride. Videos of the cameras encode in parallel.
  struct CameraFrame {
    int64_t timestamp_ns = 0;
    const uint8_t* image = nullptr;
    int width = 0;   // the image's size (0: the session's size for that camera); another size
    int height = 0;  // than the session's is refused with the camera named
    int stride = 0;
    bool dropped = false;
  };
  void WriteFrameSet(int64_t frame, const std::vector<CameraFrame>& frames);
  void WriteTruth(const std::vector<TruthRow>& rows);
  // 2-D observations of one camera's frame (blobs.csv).
  void WriteBlobs(int64_t frame, int camera, const std::vector<Observation>& blobs);
  // Finalises videos and files and marks the session complete.
  void Finish();

  const std::string& dir() const { return dir_; }
  const SessionInfo& info() const { return info_; }

 private:
  void WriteSessionFile();
  void FlushAll();

  std::string dir_;
  SessionInfo info_;
  RecordingWriterOptions options_;
  std::ofstream frames_csv_;
  std::ofstream truth_csv_;
  std::ofstream blobs_csv_;
  std::vector<std::unique_ptr<VideoWriter>> videos_;
  std::unique_ptr<ThreadPool> pool_;
  int64_t frames_since_flush_ = 0;
  bool finished_ = false;
};

// Reads a recording. Open() validates session.yaml, frames.csv and the videos (present, frame counts
// matching the 'ok' rows) and throws InputError naming the camera and the file of what is wrong.
class RecordingReader {
 public:
  struct Options {
    bool allow_incomplete = false;  // read a recording whose writer did not finish (after a crash)
    bool check_videos = true;       // count video frames against frames.csv
  };
  static RecordingReader Open(const std::string& dir, const Options& options);
  static RecordingReader Open(const std::string& dir) { return Open(dir, Options()); }

  const std::string& dir() const { return dir_; }
  const SessionInfo& info() const { return info_; }
  // All rows of frames.csv in file order.
  const std::vector<FrameRow>& rows() const { return rows_; }
  // Number of frame sets (highest frame number + 1).
  int64_t frame_count() const { return frame_count_; }
  bool has_video() const;
  bool has_truth() const;
  bool has_blobs() const;
  // blobs.csv: [frame][camera] → observations. Throws if the recording has none.
  std::vector<std::vector<std::vector<Observation>>> ReadBlobs() const;

  // Ground truth, grouped by frame (index = frame number). Throws if the recording has none.
  std::vector<std::vector<TruthRow>> ReadTruth() const;

  // Sequential reader of one camera's images, in frame order; dropped frames have no image.
  class CameraStream {
   public:
    // Next row of this camera; when ok and `image` is given, decodes its image (width×height bytes).
    bool Next(FrameRow* row, std::vector<uint8_t>* image);

   private:
    friend class RecordingReader;
    std::vector<FrameRow> rows_;
    size_t next_ = 0;
    std::unique_ptr<VideoReader> video_;
    std::string video_path_;
  };
  CameraStream OpenCamera(int camera) const;

 private:
  std::string dir_;
  SessionInfo info_;
  std::vector<FrameRow> rows_;
  int64_t frame_count_ = 0;
};

SessionInfo ParseSessionInfo(const YamlNode& node);
std::string SessionInfoToYaml(const SessionInfo& info);

}  // namespace yubi

#include "capture/recording.h"

#include <filesystem>
#include <iomanip>
#include <set>
#include <sstream>

#include "util/csv.h"
#include "util/thread_pool.h"

namespace fs = std::filesystem;

namespace yubi {

int SessionInfo::FindCamera(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i].name == name) return static_cast<int>(i);
  return -1;
}

SessionInfo ParseSessionInfo(const YamlNode& n) {
  n.CheckKeys({"format", "fps", "cameras", "rig", "marker_set", "source", "frames", "complete"});
  const std::string format = n["format"].AsString();
  if (format != "yubi.recording/1")
    n["format"].Fail("unsupported recording format '" + format + "' (expected yubi.recording/1)");
  SessionInfo info;
  info.fps = n["fps"].AsDouble(0.001, 100000);
  const YamlNode cams = n["cameras"];
  cams.RequireSequence();
  if (cams.size() == 0) cams.Fail("a recording needs at least one camera");
  for (size_t i = 0; i < cams.size(); ++i) {
    const YamlNode c = cams[i];
    c.CheckKeys({"name", "width", "height", "video"});
    RecordingCamera rc;
    rc.name = c["name"].AsString();
    rc.width = static_cast<int>(c["width"].AsInt(1, 65536));
    rc.height = static_cast<int>(c["height"].AsInt(1, 65536));
    rc.video = c.Get("video", std::string());
    if (rc.video.find('/') != std::string::npos || rc.video == "..")
      c["video"].Fail("a video must be a file name inside the recording");
    if (info.FindCamera(rc.name) >= 0) c["name"].Fail("camera '" + rc.name + "' named twice");
    info.cameras.push_back(rc);
  }
  if (n.Has("rig")) {
    info.rig = Rig::FromYaml(n["rig"]);
    for (const auto& c : info.cameras)
      if (info.rig->Find(c.name) < 0) n["rig"].Fail("the rig has no camera '" + c.name + "'");
  }
  info.marker_set = n.Get("marker_set", std::string());
  if (n.Has("source")) {
    const YamlNode s = n["source"];
    s.RequireMap();
    for (const auto& kv : s.raw()) info.source[kv.first.Scalar()] = s[kv.first.Scalar()].AsString();
  }
  info.frames = n.GetInt("frames", 0, 0, int64_t{1} << 40);
  info.complete = n.GetBool("complete", false);
  return info;
}

std::string SessionInfoToYaml(const SessionInfo& info) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "yubi.recording/1";
  out << YAML::Key << "fps" << YAML::Value << info.fps;
  out << YAML::Key << "frames" << YAML::Value << info.frames;
  out << YAML::Key << "complete" << YAML::Value << info.complete;
  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const auto& c : info.cameras) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << c.name;
    out << YAML::Key << "width" << YAML::Value << c.width;
    out << YAML::Key << "height" << YAML::Value << c.height;
    if (!c.video.empty()) out << YAML::Key << "video" << YAML::Value << c.video;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  if (!info.marker_set.empty()) out << YAML::Key << "marker_set" << YAML::Value << info.marker_set;
  if (!info.source.empty()) {
    out << YAML::Key << "source" << YAML::Value << YAML::BeginMap;
    for (const auto& [k, v] : info.source) out << YAML::Key << k << YAML::Value << v;
    out << YAML::EndMap;
  }
  if (info.rig) {
    out << YAML::Key << "rig" << YAML::Value;
    info.rig->ToYaml(out);
  }
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

namespace {

void WriteFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    if (!f) throw InputError(path + ": cannot be written");
    f << text;
    f.flush();
    if (!f) throw InputError(path + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw InputError(path + ": cannot be written: " + ec.message());
}

}  // namespace

RecordingWriter::RecordingWriter(const std::string& dir, SessionInfo info,
                                 const RecordingWriterOptions& options)
    : dir_(dir), info_(std::move(info)), options_(options) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw InputError(dir + ": exists and is not a folder");
    if (!fs::is_empty(dir, ec) && !options.overwrite)
      throw InputError(dir + ": folder is not empty (refusing to overwrite a recording)");
  } else {
    fs::create_directories(dir, ec);
    if (ec) throw InputError(dir + ": cannot create the folder: " + ec.message());
  }
  if (info_.cameras.empty()) throw InputError(dir + ": a recording needs at least one camera");
  info_.complete = false;
  info_.frames = 0;
  const char* ext = options.codec == VideoCodec::kFfv1 ? ".mkv" : ".avi";
  for (size_t i = 0; i < info_.cameras.size(); ++i)
    info_.cameras[i].video = options.video ? "cam" + std::to_string(i) + ext : "";
  WriteSessionFile();
  frames_csv_.open(dir + "/frames.csv", std::ios::trunc);
  if (!frames_csv_) throw InputError(dir + "/frames.csv: cannot be written");
  frames_csv_ << "frame,camera,timestamp_ns,status\n";
  if (options.video) {
    for (const auto& c : info_.cameras)
      videos_.push_back(std::make_unique<VideoWriter>(dir + "/" + c.video, c.width, c.height,
                                                      info_.fps));
    pool_ = std::make_unique<ThreadPool>(std::max(1, options.encoder_threads));
  }
}

RecordingWriter::~RecordingWriter() {
  // An unfinished writer leaves what it has written readable, marked incomplete.
  if (!finished_) {
    try {
      FlushAll();
      for (auto& v : videos_) v->Close();
    } catch (...) {
    }
  }
}

void RecordingWriter::WriteSessionFile() {
  WriteFileAtomically(dir_ + "/session.yaml", SessionInfoToYaml(info_));
}

void RecordingWriter::WriteFrameSet(int64_t frame, const std::vector<CameraFrame>& frames) {
  if (finished_) throw InputError(dir_ + ": write after the recording was finished");
  if (frames.size() != info_.cameras.size())
    throw InputError(dir_ + ": frame set has " + std::to_string(frames.size()) +
                     " cameras, the recording " + std::to_string(info_.cameras.size()));
  // Every camera is checked before anything of the set is written.
  for (size_t i = 0; i < frames.size(); ++i) {
    const bool dropped = frames[i].dropped;
    if (!dropped && !videos_.empty() && frames[i].image == nullptr)
      throw InputError(dir_ + ": camera '" + info_.cameras[i].name + "' frame " +
                       std::to_string(frame) + " has no image");
    const RecordingCamera& sc = info_.cameras[i];
    if (!dropped && !videos_.empty() &&
        ((frames[i].width != 0 && frames[i].width != sc.width) ||
         (frames[i].height != 0 && frames[i].height != sc.height) ||
         (frames[i].stride != 0 && frames[i].stride < (frames[i].width ? frames[i].width : sc.width))))
      throw InputError(dir_ + ": camera '" + sc.name + "' frame " + std::to_string(frame) + " is " +
                       std::to_string(frames[i].width) + "x" + std::to_string(frames[i].height) +
                       " (stride " + std::to_string(frames[i].stride) + "), the recording's video " +
                       std::to_string(sc.width) + "x" + std::to_string(sc.height));
  }
  for (size_t i = 0; i < frames.size(); ++i)
    frames_csv_ << frame << ',' << info_.cameras[i].name << ',' << frames[i].timestamp_ns << ','
                << (frames[i].dropped ? "dropped" : "ok") << '\n';
  if (!videos_.empty()) {
    pool_->ParallelFor(static_cast<int>(frames.size()), [&](int i) {
      const CameraFrame& f = frames[i];
      if (f.dropped) return;
      videos_[i]->Write(f.image, f.stride > 0 ? f.stride : info_.cameras[i].width);
    });
  }
  info_.frames = std::max(info_.frames, frame + 1);
  if (++frames_since_flush_ >= std::max<int64_t>(1, static_cast<int64_t>(info_.fps))) FlushAll();
}

void RecordingWriter::WriteTruth(const std::vector<TruthRow>& rows) {
  if (!truth_csv_.is_open()) {
    truth_csv_.open(dir_ + "/ground_truth.csv", std::ios::trunc);
    if (!truth_csv_) throw InputError(dir_ + "/ground_truth.csv: cannot be written");
    truth_csv_ << "frame,timestamp_ns,label,x,y,z,visible_cameras\n";
    truth_csv_ << std::setprecision(10);
  }
  for (const TruthRow& r : rows) {
    truth_csv_ << r.frame << ',' << r.timestamp_ns << ',' << r.label << ',' << r.position.x() << ','
               << r.position.y() << ',' << r.position.z() << ',';
    for (size_t i = 0; i < r.visible_cameras.size(); ++i)
      truth_csv_ << (i ? ";" : "") << r.visible_cameras[i];
    truth_csv_ << '\n';
  }
}

void RecordingWriter::WriteBlobs(int64_t frame, int camera, const std::vector<Observation>& blobs) {
  if (!blobs_csv_.is_open()) {
    blobs_csv_.open(dir_ + "/blobs.csv", std::ios::trunc);
    if (!blobs_csv_) throw InputError(dir_ + "/blobs.csv: cannot be written");
    blobs_csv_ << "frame,camera,x,y,area,peak,flags\n";
    blobs_csv_ << std::setprecision(9);
  }
  for (const Observation& o : blobs)
    blobs_csv_ << frame << ',' << info_.cameras.at(camera).name << ',' << o.x << ',' << o.y << ','
               << o.area << ',' << o.peak << ',' << int(o.flags) << '\n';
}

void RecordingWriter::FlushAll() {
  frames_since_flush_ = 0;
  frames_csv_.flush();
  if (truth_csv_.is_open()) truth_csv_.flush();
  if (blobs_csv_.is_open()) blobs_csv_.flush();
  for (auto& v : videos_) v->Flush();
  if (!frames_csv_) throw InputError(dir_ + "/frames.csv: write failed (disk full?)");
}

void RecordingWriter::Finish() {
  if (finished_) return;
  FlushAll();
  for (auto& v : videos_) v->Close();
  frames_csv_.close();
  if (truth_csv_.is_open()) truth_csv_.close();
  if (blobs_csv_.is_open()) blobs_csv_.close();
  finished_ = true;
  info_.complete = true;
  WriteSessionFile();
}

RecordingReader RecordingReader::Open(const std::string& dir, const Options& options) {
  RecordingReader r;
  r.dir_ = dir;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(dir + ": no such recording folder");
  r.info_ = ParseSessionInfo(YamlNode::LoadFile(dir + "/session.yaml"));
  if (!r.info_.complete && !options.allow_incomplete)
    throw InputError(dir + "/session.yaml: the recording is incomplete (its writer did not finish)");
  CsvReader csv(dir + "/frames.csv", {"frame", "camera", "timestamp_ns", "status"});
  std::vector<std::string> f;
  std::vector<int64_t> last_frame(r.info_.cameras.size(), -1);
  std::vector<int64_t> ok_rows(r.info_.cameras.size(), 0);
  while (csv.Next(&f)) {
    FrameRow row;
    row.frame = csv.ToInt(f[0], "frame");
    if (row.frame < 0) csv.Fail("frame: must not be negative");
    row.camera = r.info_.FindCamera(f[1]);
    if (row.camera < 0) csv.Fail("camera: '" + f[1] + "' is not a camera of session.yaml");
    row.timestamp_ns = csv.ToInt(f[2], "timestamp_ns");
    if (f[3] == "ok") {
      row.ok = true;
    } else if (f[3] == "dropped") {
      row.ok = false;
    } else {
      csv.Fail("status: expected ok or dropped, got '" + f[3] + "'");
    }
    if (row.frame <= last_frame[row.camera])
      csv.Fail("frame " + std::to_string(row.frame) + " of camera '" + f[1] +
               "' is not after its previous frame");
    last_frame[row.camera] = row.frame;
    if (row.ok) ++ok_rows[row.camera];
    r.frame_count_ = std::max(r.frame_count_, row.frame + 1);
    r.rows_.push_back(row);
  }
  if (options.check_videos) {
    for (size_t i = 0; i < r.info_.cameras.size(); ++i) {
      const auto& c = r.info_.cameras[i];
      if (c.video.empty()) continue;
      const std::string path = dir + "/" + c.video;
      if (!fs::exists(path))
        throw InputError(path + ": video of camera '" + c.name + "' is missing");
      const int64_t n = CountVideoFrames(path);
      // After a crash the video may hold up to a second less than the rows; a finished recording
      // must match exactly.
      if (n != ok_rows[i] && (r.info_.complete || n > ok_rows[i]))
        throw InputError(path + ": video of camera '" + c.name + "' has " + std::to_string(n) +
                         " frames but frames.csv lists " + std::to_string(ok_rows[i]) + " ok frames");
    }
  }
  return r;
}

bool RecordingReader::has_video() const {
  for (const auto& c : info_.cameras)
    if (!c.video.empty()) return true;
  return false;
}

bool RecordingReader::has_truth() const { return fs::exists(dir_ + "/ground_truth.csv"); }
bool RecordingReader::has_blobs() const { return fs::exists(dir_ + "/blobs.csv"); }

std::vector<std::vector<std::vector<Observation>>> RecordingReader::ReadBlobs() const {
  // The flags column is optional (older files).
  CsvReader csv(dir_ + "/blobs.csv", {"frame", "camera", "x", "y", "area", "peak"});
  const int flags_col = csv.Column("flags");
  std::vector<std::vector<std::vector<Observation>>> out(
      frame_count_, std::vector<std::vector<Observation>>(info_.cameras.size()));
  std::vector<std::string> f;
  while (csv.Next(&f)) {
    const int64_t frame = csv.ToInt(f[0], "frame");
    if (frame < 0) csv.Fail("frame: must not be negative");
    const int cam = info_.FindCamera(f[1]);
    if (cam < 0) csv.Fail("camera: '" + f[1] + "' is not a camera of session.yaml");
    Observation o;
    o.x = static_cast<float>(csv.ToDouble(f[2], "x"));
    o.y = static_cast<float>(csv.ToDouble(f[3], "y"));
    o.area = static_cast<float>(csv.ToDouble(f[4], "area"));
    o.peak = static_cast<float>(csv.ToDouble(f[5], "peak"));
    if (flags_col >= 0) o.flags = static_cast<uint8_t>(csv.ToInt(f[flags_col], "flags"));
    if (static_cast<size_t>(frame) >= out.size())
      out.resize(frame + 1, std::vector<std::vector<Observation>>(info_.cameras.size()));
    out[frame][cam].push_back(o);
  }
  return out;
}

std::vector<std::vector<TruthRow>> RecordingReader::ReadTruth() const {
  CsvReader csv(dir_ + "/ground_truth.csv",
                {"frame", "timestamp_ns", "label", "x", "y", "z", "visible_cameras"});
  std::vector<std::vector<TruthRow>> out(frame_count_);
  std::vector<std::string> f;
  while (csv.Next(&f)) {
    TruthRow t;
    t.frame = csv.ToInt(f[0], "frame");
    if (t.frame < 0) csv.Fail("frame: must not be negative");
    t.timestamp_ns = csv.ToInt(f[1], "timestamp_ns");
    t.label = f[2];
    t.position = {csv.ToDouble(f[3], "x"), csv.ToDouble(f[4], "y"), csv.ToDouble(f[5], "z")};
    std::stringstream ss(f[6]);
    std::string name;
    while (std::getline(ss, name, ';'))
      if (!name.empty()) t.visible_cameras.push_back(name);
    if (static_cast<size_t>(t.frame) >= out.size()) out.resize(t.frame + 1);
    out[t.frame].push_back(std::move(t));
  }
  return out;
}

RecordingReader::CameraStream RecordingReader::OpenCamera(int camera) const {
  CameraStream s;
  for (const auto& r : rows_)
    if (r.camera == camera) s.rows_.push_back(r);
  const auto& c = info_.cameras.at(camera);
  if (!c.video.empty()) {
    s.video_path_ = dir_ + "/" + c.video;
    s.video_ = std::make_unique<VideoReader>(s.video_path_);
    if (s.video_->width() != c.width || s.video_->height() != c.height)
      throw InputError(s.video_path_ + ": video of camera '" + c.name + "' is " +
                       std::to_string(s.video_->width()) + "x" + std::to_string(s.video_->height()) +
                       ", session.yaml says " + std::to_string(c.width) + "x" +
                       std::to_string(c.height));
  }
  return s;
}

bool RecordingReader::CameraStream::Next(FrameRow* row, std::vector<uint8_t>* image) {
  if (next_ >= rows_.size()) return false;
  *row = rows_[next_++];
  if (row->ok && video_) {
    std::vector<uint8_t> scratch;
    std::vector<uint8_t>* dst = image != nullptr ? image : &scratch;
    dst->resize(static_cast<size_t>(video_->width()) * video_->height());
    if (!video_->Read(dst->data()))
      throw InputError(video_path_ + ": video ends before frame " + std::to_string(row->frame));
  }
  return true;
}

}  // namespace yubi

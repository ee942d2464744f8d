#include "capture/recording.h"

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <set>
#include <sstream>
#include <thread>

#include "capture/frame.h"

#include "util/check.h"
#include "util/csv.h"
#include "util/file.h"
#include "util/thread_pool.h"

namespace fs = std::filesystem;

namespace yubi {

int SessionInfo::FindCamera(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i].name == name) return static_cast<int>(i);
  return -1;
}

SessionInfo ParseSessionInfo(const YamlNode& n) {
  n.CheckKeys({"format", "fps", "cameras", "rig", "marker_set", "source", "frames", "complete",
               "video_every"});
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
    c.CheckKeys({"name", "width", "height", "video", "regions"});
    RecordingCamera rc;
    rc.name = c["name"].AsString();
    rc.width = static_cast<int>(c["width"].AsInt(1, 65536));
    rc.height = static_cast<int>(c["height"].AsInt(1, 65536));
    rc.video = c.Get("video", std::string());
    if (rc.video.find('/') != std::string::npos || rc.video == "..")
      c["video"].Fail("a video must be a file name inside the recording");
    rc.regions = c.Get("regions", std::string());
    if (rc.regions.find('/') != std::string::npos || rc.regions == "..")
      c["regions"].Fail("marker regions must be a file name inside the recording");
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
  info.video_every = static_cast<int>(n.GetInt("video_every", 0, 0, 1 << 20));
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
  if (info.video_every > 0) out << YAML::Key << "video_every" << YAML::Value << info.video_every;
  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const auto& c : info.cameras) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << c.name;
    out << YAML::Key << "width" << YAML::Value << c.width;
    out << YAML::Key << "height" << YAML::Value << c.height;
    if (!c.video.empty()) out << YAML::Key << "video" << YAML::Value << c.video;
    if (!c.regions.empty()) out << YAML::Key << "regions" << YAML::Value << c.regions;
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

void LowerThreadToBackground() {
  // SCHED_BATCH: never preempts a waking thread; nice 19: the smallest share beside any other.
  // (SCHED_IDLE would starve it entirely behind any other load of the machine, not only ours.)
  sched_param sp{};
  sp.sched_priority = 0;
  pthread_setschedparam(pthread_self(), SCHED_BATCH, &sp);
  LowerThreadPriority(19);
}

void LowerThreadPriority(int nice) {
  // On Linux the nice value is per thread: PRIO_PROCESS with the thread id sets this thread's.
  setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), nice);
}

void RecordingWriter::RowFile::Open(const std::string& path) {
  path_ = path;
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(path + ": cannot be written: " + std::strerror(errno));
}

void RecordingWriter::RowFile::Flush() {
  size_t done = 0;
  while (done < buf_.size()) {
    const ssize_t n = ::write(fd_, buf_.data() + done, buf_.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw InputError(path_ + ": write failed: " + std::strerror(errno));
    done += static_cast<size_t>(n);
  }
  buf_.clear();
}

void RecordingWriter::RowFile::Close() {
  if (fd_ < 0) return;
  Flush();
  ::close(fd_);
  fd_ = -1;
}

RecordingWriter::RowFile::~RowFile() {
  if (fd_ >= 0) ::close(fd_);
}

namespace {

// Appends a number without the locale and allocation of a stream.
void AppendInt(std::string* s, int64_t v) { *s += std::to_string(v); }
void AppendFloat(std::string* s, double v) {
  char b[32];
  const int n = std::snprintf(b, sizeof(b), "%.9g", v);
  s->append(b, static_cast<size_t>(n));
}

}  // namespace

std::string RecordingWriterOptions::Check() const {
  return check::First({check::Range("region_margin", region_margin, 0, 64),
                       check::Range("encoder_threads", encoder_threads, 1, 64),
                       check::Range("slice_threads", slice_threads, 1, 64)});
}

RecordingWriter::RecordingWriter(const std::string& dir, SessionInfo info,
                                 const RecordingWriterOptions& options)
    : dir_(dir), info_(std::move(info)), options_(options) {
  if (const std::string p = options.Check(); !p.empty())
    throw InputError(dir + ": recording options: " + p);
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
  if (!options.video) info_.video_every = 0;
  const char* ext = options.codec == VideoCodec::kFfv1 ? ".mkv" : ".avi";
  for (size_t i = 0; i < info_.cameras.size(); ++i)
    info_.cameras[i].video = options.video ? "cam" + std::to_string(i) + ext : "";
  for (size_t i = 0; i < info_.cameras.size(); ++i) {
    RecordingCamera& c = info_.cameras[i];
    c.regions = options.regions ? "cam" + std::to_string(i) + ".regions" : "";
    if (!options.regions) continue;
    regions_.push_back(std::make_unique<RegionWriter>(dir + "/" + c.regions, c.width, c.height,
                                                      options.region_margin));
    region_frames_.push_back(std::make_unique<std::atomic<int64_t>>(0));
  }
  WriteSessionFile();
  frames_csv_.Open(dir + "/frames.csv");
  frames_csv_.buf() = "frame,camera,timestamp_ns,status,video\n";
  frames_csv_.Flush();
  if (options.video) {
    for (size_t i = 0; i < info_.cameras.size(); ++i) videos_.push_back(std::make_unique<Video>());
    auto open_all = [&] {
      for (size_t i = 0; i < info_.cameras.size(); ++i) {
        const auto& c = info_.cameras[i];
        videos_[i]->writer = std::make_unique<VideoWriter>(dir + "/" + c.video, c.width, c.height,
                                                           info_.fps, options.slice_threads);
      }
    };
    if (options.idle_priority) {
      // The encoders' slice threads are made by the thread that opens them and inherit its class.
      std::exception_ptr error;
      std::thread t([&] {
        LowerThreadToBackground();
        try {
          open_all();
        } catch (...) {
          error = std::current_exception();
        }
      });
      t.join();
      if (error) std::rethrow_exception(error);
    } else {
      open_all();
    }
    pool_ = std::make_unique<ThreadPool>(std::max(1, options.encoder_threads));
  }
  last_flush_ns_ = MonotonicNs();
}

RecordingWriter::~RecordingWriter() {
  // An unfinished writer leaves what it has written readable, marked incomplete.
  if (!finished_) {
    try {
      FlushAll();
      for (auto& v : videos_) {
        std::lock_guard<std::mutex> lock(v->mu);
        v->writer->Close();
      }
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
    const bool with_image = !frames[i].dropped && !videos_.empty() && frames[i].image != nullptr;
    const RecordingCamera& sc = info_.cameras[i];
    if (with_image && ((frames[i].width != 0 && frames[i].width != sc.width) ||
                       (frames[i].height != 0 && frames[i].height != sc.height) ||
                       (frames[i].stride != 0 &&
                        frames[i].stride < (frames[i].width ? frames[i].width : sc.width))))
      throw InputError(dir_ + ": camera '" + sc.name + "' frame " + std::to_string(frame) + " is " +
                       std::to_string(frames[i].width) + "x" + std::to_string(frames[i].height) +
                       " (stride " + std::to_string(frames[i].stride) +
                       "), the recording's video " + std::to_string(sc.width) + "x" +
                       std::to_string(sc.height));
  }
  // Flushed before this set's rows: the previous set's rows and observations are whole.
  FlushIfDue();
  std::string& out = frames_csv_.buf();
  for (size_t i = 0; i < frames.size(); ++i) {
    const CameraFrame& f = frames[i];
    const bool video = !f.dropped && !videos_.empty() && (f.image != nullptr || f.video_later);
    AppendInt(&out, frame);
    out += ',';
    out += info_.cameras[i].name;
    out += ',';
    AppendInt(&out, f.timestamp_ns);
    out += f.dropped ? ",dropped," : ",ok,";
    out += video ? "1\n" : "0\n";
  }
  bool any_image = false;
  for (const CameraFrame& f : frames) any_image = any_image || (!f.dropped && f.image != nullptr);
  if (!videos_.empty() && any_image) {
    pool_->ParallelFor(static_cast<int>(frames.size()), [&](int i) {
      const CameraFrame& f = frames[i];
      if (f.dropped || f.image == nullptr) return;
      std::lock_guard<std::mutex> lock(videos_[i]->mu);
      videos_[i]->writer->Write(f.image, f.stride > 0 ? f.stride : info_.cameras[i].width);
      ++videos_[i]->frames;
    });
  }
  info_.frames = std::max(info_.frames, frame + 1);
}

void RecordingWriter::WriteVideo(int camera, const uint8_t* image, int stride) {
  if (videos_.empty()) throw InputError(dir_ + ": the recording has no video");
  Video& v = *videos_.at(camera);
  std::lock_guard<std::mutex> lock(v.mu);
  v.writer->Write(image, stride > 0 ? stride : info_.cameras[camera].width);
  ++v.frames;
  const int64_t now = MonotonicNs();
  if (now - v.last_flush_ns >= 1000000000LL) {
    v.writer->Flush();
    v.last_flush_ns = now;
  }
}

void RecordingWriter::FlushVideoIfDue(int camera) {
  if (videos_.empty()) return;
  Video& v = *videos_.at(camera);
  std::lock_guard<std::mutex> lock(v.mu);
  const int64_t now = MonotonicNs();
  if (now - v.last_flush_ns >= 1000000000LL) {
    v.writer->Flush();
    v.last_flush_ns = now;
  }
}

int64_t RecordingWriter::video_frames(int camera) const {
  if (videos_.empty()) return 0;
  return videos_.at(camera)->frames.load();
}

void RecordingWriter::SetVideoEvery(int every, const std::string& why) {
  info_.video_every = videos_.empty() ? 0 : every;
  if (!why.empty()) info_.source["video"] = why;
  WriteSessionFile();
}

void RecordingWriter::FlushIfDue() {
  // Twice a second: a writer below the capture may be held back a while on a busy machine, and a
  // crash still loses less than the last second.
  if (MonotonicNs() - last_flush_ns_ >= 500000000LL) FlushAll();
}

void RecordingWriter::WriteTruth(const std::vector<TruthRow>& rows) {
  if (!truth_csv_.is_open()) {
    truth_csv_.Open(dir_ + "/ground_truth.csv");
    truth_csv_.buf() += "frame,timestamp_ns,label,x,y,z,visible_cameras\n";
  }
  std::ostringstream o;
  o << std::setprecision(10);
  for (const TruthRow& r : rows) {
    o << r.frame << ',' << r.timestamp_ns << ',' << r.label << ',' << r.position.x() << ','
      << r.position.y() << ',' << r.position.z() << ',';
    for (size_t i = 0; i < r.visible_cameras.size(); ++i)
      o << (i ? ";" : "") << r.visible_cameras[i];
    o << '\n';
  }
  truth_csv_.buf() += o.str();
}

void RecordingWriter::WriteBlobs(int64_t frame, int camera, const std::vector<Observation>& blobs) {
  if (!blobs_csv_.is_open()) {
    blobs_csv_.Open(dir_ + "/blobs.csv");
    blobs_csv_.buf() += "frame,camera,x,y,area,peak,flags\n";
  }
  const std::string& name = info_.cameras.at(camera).name;
  std::string& out = blobs_csv_.buf();
  for (const Observation& o : blobs) {
    AppendInt(&out, frame);
    out += ',';
    out += name;
    out += ',';
    AppendFloat(&out, o.x);
    out += ',';
    AppendFloat(&out, o.y);
    out += ',';
    AppendFloat(&out, o.area);
    out += ',';
    AppendFloat(&out, o.peak);
    out += ',';
    AppendInt(&out, o.flags);
    out += '\n';
  }
}

void RecordingWriter::WriteRegions(int64_t frame, int camera, const RegionFrame& regions) {
  if (regions_.empty()) throw InputError(dir_ + ": the recording has no marker regions");
  regions_.at(camera)->Append(regions, frame);
  ++*region_frames_[camera];
}

int64_t RecordingWriter::region_frames(int camera) const {
  if (region_frames_.empty()) return 0;
  return region_frames_.at(camera)->load();
}

void RecordingWriter::FlushAll() {
  last_flush_ns_ = MonotonicNs();
  // Regions first too: every ok row on disk has them.
  for (auto& r : regions_) r->Flush();
  // Observations before the rows that point at them, so that a crash between the two leaves no
  // ok row whose blobs are missing.
  if (blobs_csv_.is_open()) blobs_csv_.Flush();
  if (truth_csv_.is_open()) truth_csv_.Flush();
  frames_csv_.Flush();
  for (auto& v : videos_) {
    std::unique_lock<std::mutex> lock(v->mu, std::try_to_lock);
    // A video busy on its encoder thread flushes itself (WriteVideo).
    if (lock.owns_lock()) {
      v->writer->Flush();
      v->last_flush_ns = last_flush_ns_;
    }
  }
}

void RecordingWriter::Finish() {
  if (finished_) return;
  FlushAll();
  for (auto& v : videos_) {
    std::lock_guard<std::mutex> lock(v->mu);
    v->writer->Close();
  }
  frames_csv_.Close();
  truth_csv_.Close();
  blobs_csv_.Close();
  for (auto& r : regions_) r->Close();
  // A camera that delivered no pixels (a replay of observations) has no regions: none are listed.
  for (size_t i = 0; i < regions_.size(); ++i)
    if (region_frames_[i]->load() == 0) {
      std::error_code ec;
      fs::remove(dir_ + "/" + info_.cameras[i].regions, ec);
      info_.cameras[i].regions.clear();
    }
  finished_ = true;
  info_.complete = true;
  WriteSessionFile();
}

namespace {

// Frame numbers run on from the frames before them (a recording counts its frame sets from 0, with
// gaps where sets were dropped): a jump of more than this is a broken file. Readers size their
// per-frame tables by the highest frame number, so it must stay near the data.
constexpr int64_t kMaxFrameJump = int64_t{1} << 20;  // 2.4 hours at 120 fps

void CheckFrameJump(const CsvReader& csv, int64_t frame, int64_t frames_before) {
  if (frame > frames_before + kMaxFrameJump)
    csv.Fail("frame: " + std::to_string(frame) + " is more than " + std::to_string(kMaxFrameJump) +
             " frames past the " + std::to_string(frames_before) + " frame(s) before it");
}

// A bad row's error with the frame it names, when its first field is one.
std::string WithFrame(const InputError& e, const std::vector<std::string>& fields) {
  std::string what = e.what();
  if (!fields.empty() && !fields[0].empty() &&
      fields[0].find_first_not_of("0123456789") == std::string::npos && fields[0].size() < 19)
    what += " (frame " + fields[0] + ")";
  return what;
}

// A cut last line: a refusal, or (allow) a line left out.
void CheckCutLine(const CsvReader& csv, bool allow,
                  const std::function<void(const std::string&)>& skip) {
  if (csv.cut_line() == 0) return;
  const std::string what = csv.path() + ":" + std::to_string(csv.cut_line()) +
                           ": the last line is cut short (no line end)";
  if (!allow) throw InputError(what + "; read the rows before it with --allow-incomplete");
  skip(what + ": left out");
}

const char* const kAllowHint = "; read the rest with --allow-incomplete";

void ReportSkip(const RecordingReader::Options& options, const std::string& what) {
  if (options.on_skip) {
    options.on_skip(what);
  } else {
    std::fprintf(stderr, "skipped: %s\n", what.c_str());
  }
}

}  // namespace

void RecordingReader::Skip(const std::string& what) const { ReportSkip(options_, what); }

RecordingReader RecordingReader::Open(const std::string& dir, const Options& options) {
  RecordingReader r;
  r.dir_ = dir;
  r.options_ = options;
  const bool allow = options.allow_incomplete;
  const auto skip = [&r](const std::string& what) { r.Skip(what); };
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(dir + ": no such recording folder");
  r.info_ = ParseSessionInfo(YamlNode::LoadFile(dir + "/session.yaml"));
  if (!r.info_.complete && !options.allow_incomplete)
    throw InputError(dir +
                     "/session.yaml: the recording is incomplete (its writer did not finish); "
                     "read what it holds with --allow-incomplete");
  const bool complete = r.info_.complete;
  CsvReader csv(dir + "/frames.csv", {"frame", "camera", "timestamp_ns", "status"});
  // Older recordings have no video column: their ok rows are all in the video.
  const int video_col = csv.Column("video");
  std::vector<std::string> f;
  std::vector<int64_t> last_frame(r.info_.cameras.size(), -1);
  std::vector<int64_t> video_rows(r.info_.cameras.size(), 0);
  // After a row left out, a camera's images can no longer be matched to its rows.
  std::vector<bool> images_unmatched(r.info_.cameras.size(), false);
  while (true) {
    FrameRow row;
    f.clear();
    try {
      if (!csv.Next(&f)) break;
      if (video_col >= 0 && f.size() <= static_cast<size_t>(video_col)) csv.Fail("video: missing");
      row.frame = csv.ToInt(f[0], "frame");
      if (row.frame < 0) csv.Fail("frame: must not be negative");
      CheckFrameJump(csv, row.frame, r.frame_count_);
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
      if (video_col >= 0) {
        const std::string& v = f[video_col];
        if (v != "0" && v != "1") csv.Fail("video: expected 0 or 1, got '" + v + "'");
        row.video = v == "1";
      } else {
        row.video = row.ok;
      }
      if (row.video && !row.ok) csv.Fail("video: a dropped frame has no image");
      if (row.video && r.info_.cameras[row.camera].video.empty())
        csv.Fail("video: camera '" + f[1] + "' has no video in session.yaml");
      if (row.frame <= last_frame[row.camera])
        csv.Fail("frame " + std::to_string(row.frame) + " of camera '" + f[1] +
                 "' is not after its previous frame");
    } catch (const InputError& e) {
      // A writer killed in the middle of a row leaves it cut; a damaged file, any row.
      if (!allow) throw InputError(WithFrame(e, f) + kAllowHint);
      skip(WithFrame(e, f) + ": row left out");
      const int cam = f.size() > 1 ? r.info_.FindCamera(f[1]) : -1;
      for (size_t c = 0; c < images_unmatched.size(); ++c)
        if (cam < 0 || static_cast<int>(c) == cam) images_unmatched[c] = true;
      continue;
    }
    last_frame[row.camera] = row.frame;
    if (images_unmatched[row.camera]) row.video = false;
    if (row.video) ++video_rows[row.camera];
    r.frame_count_ = std::max(r.frame_count_, row.frame + 1);
    r.rows_.push_back(row);
  }
  CheckCutLine(csv, allow, skip);
  for (size_t c = 0; c < images_unmatched.size(); ++c)
    if (images_unmatched[c] && !r.info_.cameras[c].video.empty())
      skip(dir + "/frames.csv: camera '" + r.info_.cameras[c].name +
           "': its images after the row left out are not read (its observations are)");
  if (options.check_videos) {
    for (size_t i = 0; i < r.info_.cameras.size(); ++i) {
      const auto& c = r.info_.cameras[i];
      if (c.video.empty()) continue;
      const std::string path = dir + "/" + c.video;
      if (!fs::exists(path))
        throw InputError(path + ": video of camera '" + c.name + "' is missing");
      int64_t n = 0;
      try {
        n = CountVideoFrames(path);
      } catch (const InputError& e) {
        // A video that was to hold no frame (or whose writer was killed before its first packets
        // reached the disk) has a header only, or less, which does not open as a video.
        if (complete && video_rows[i] > 0 && !allow)
          throw InputError(e.what() + std::string(kAllowHint));
        if (video_rows[i] > 0) skip(std::string(e.what()) + ": its images are not read");
        n = 0;
      }
      // After a crash the video may hold fewer frames than the rows that name one (the encoder was
      // behind, the last packets were not flushed), or more (the rows of the last moment were not
      // flushed: those frames are left unread); a finished recording must match exactly, unless
      // read as it is (a video cut short).
      if (n != video_rows[i] && complete && (n > video_rows[i] || !allow)) {
        std::string first;  // the first row whose image the video lacks
        int64_t seen = 0;
        for (const FrameRow& row : r.rows_)
          if (row.camera == static_cast<int>(i) && row.video && ++seen == n + 1)
            first = ": its images end before frame " + std::to_string(row.frame) + kAllowHint;
        throw InputError(path + ": video of camera '" + c.name + "' has " + std::to_string(n) +
                         " frames but frames.csv lists " + std::to_string(video_rows[i]) +
                         " frames with video" + first);
      }
      if (n < video_rows[i]) {
        // Those rows keep their observations; their images are gone.
        int64_t seen = 0, from = -1;
        for (FrameRow& row : r.rows_)
          if (row.camera == static_cast<int>(i) && row.video && ++seen > n) {
            if (from < 0) from = row.frame;
            row.video = false;
          }
        skip(path + ": video of camera '" + c.name + "' ends after " + std::to_string(n) + " of " +
             std::to_string(video_rows[i]) + " frames: frame " + std::to_string(from) +
             " and the later ones keep their observations without an image");
      }
    }
  }
  return r;
}

bool RecordingReader::video_complete() const {
  if (!has_video()) return false;
  for (const FrameRow& r : rows_)
    if (r.ok && !r.video) return false;
  return true;
}

bool RecordingReader::has_video() const {
  for (const auto& c : info_.cameras)
    if (!c.video.empty()) return true;
  return false;
}

bool RecordingReader::has_truth() const { return fs::exists(dir_ + "/ground_truth.csv"); }
bool RecordingReader::has_blobs() const { return fs::exists(dir_ + "/blobs.csv"); }

bool RecordingReader::has_regions() const {
  for (const auto& c : info_.cameras)
    if (c.regions.empty()) return false;
  return true;
}

RegionReader RecordingReader::OpenRegions(int camera) const {
  const RecordingCamera& c = info_.cameras.at(camera);
  if (c.regions.empty())
    throw InputError(dir_ + "/session.yaml: camera '" + c.name + "' has no marker regions");
  // A crash cuts the last zstd frame; so may damage to a finished recording, read anyway.
  RegionReader r(dir_ + "/" + c.regions, !info_.complete || options_.allow_incomplete);
  if (r.width() != c.width || r.height() != c.height)
    throw InputError(r.path() + ": marker regions of camera '" + c.name + "' are " +
                     std::to_string(r.width()) + "x" + std::to_string(r.height()) +
                     ", session.yaml says " + std::to_string(c.width) + "x" +
                     std::to_string(c.height));
  return r;
}

std::vector<std::vector<std::vector<Observation>>> RecordingReader::ReadBlobs() const {
  // The flags column is optional (older files).
  CsvReader csv(dir_ + "/blobs.csv", {"frame", "camera", "x", "y", "area", "peak"});
  const int flags_col = csv.Column("flags");
  std::vector<std::vector<std::vector<Observation>>> out(
      frame_count_, std::vector<std::vector<Observation>>(info_.cameras.size()));
  std::vector<std::string> f;
  while (true) {
    f.clear();
    int64_t frame = 0;
    int cam = 0;
    Observation o;
    try {
      if (!csv.Next(&f)) break;
      frame = csv.ToInt(f[0], "frame");
      if (frame < 0) csv.Fail("frame: must not be negative");
      CheckFrameJump(csv, frame, static_cast<int64_t>(out.size()));
      cam = info_.FindCamera(f[1]);
      if (cam < 0) csv.Fail("camera: '" + f[1] + "' is not a camera of session.yaml");
      o.x = static_cast<float>(csv.ToDouble(f[2], "x"));
      o.y = static_cast<float>(csv.ToDouble(f[3], "y"));
      o.area = static_cast<float>(csv.ToDouble(f[4], "area"));
      o.peak = static_cast<float>(csv.ToDouble(f[5], "peak"));
      if (flags_col >= 0) o.flags = static_cast<uint8_t>(csv.ToInt(f[flags_col], "flags"));
    } catch (const InputError& e) {
      if (!options_.allow_incomplete) throw InputError(WithFrame(e, f) + kAllowHint);
      Skip(WithFrame(e, f) + ": observation left out");
      continue;
    }
    if (static_cast<size_t>(frame) >= out.size())
      out.resize(frame + 1, std::vector<std::vector<Observation>>(info_.cameras.size()));
    out[frame][cam].push_back(o);
  }
  CheckCutLine(csv, options_.allow_incomplete, [this](const std::string& w) { Skip(w); });
  return out;
}

RecordingReader::SharedBlobs RecordingReader::ReadBlobsShared() const {
  std::lock_guard<std::mutex> lock(blobs_cache_->mu);
  if (!blobs_cache_->blobs) blobs_cache_->blobs = std::make_shared<const Blobs>(ReadBlobs());
  return blobs_cache_->blobs;
}

std::vector<std::vector<TruthRow>> RecordingReader::ReadTruth() const {
  CsvReader csv(dir_ + "/ground_truth.csv",
                {"frame", "timestamp_ns", "label", "x", "y", "z", "visible_cameras"});
  std::vector<std::vector<TruthRow>> out(frame_count_);
  std::vector<std::string> f;
  while (true) {
    f.clear();
    TruthRow t;
    try {
      if (!csv.Next(&f)) break;
      t.frame = csv.ToInt(f[0], "frame");
      if (t.frame < 0) csv.Fail("frame: must not be negative");
      CheckFrameJump(csv, t.frame, static_cast<int64_t>(out.size()));
      t.timestamp_ns = csv.ToInt(f[1], "timestamp_ns");
      t.label = f[2];
      t.position = {csv.ToDouble(f[3], "x"), csv.ToDouble(f[4], "y"), csv.ToDouble(f[5], "z")};
    } catch (const InputError& e) {
      if (!options_.allow_incomplete) throw InputError(WithFrame(e, f) + kAllowHint);
      Skip(WithFrame(e, f) + ": row left out");
      continue;
    }
    std::stringstream ss(f[6]);
    std::string name;
    while (std::getline(ss, name, ';'))
      if (!name.empty()) t.visible_cameras.push_back(name);
    if (static_cast<size_t>(t.frame) >= out.size()) out.resize(t.frame + 1);
    out[t.frame].push_back(std::move(t));
  }
  CheckCutLine(csv, options_.allow_incomplete, [this](const std::string& w) { Skip(w); });
  return out;
}

RecordingReader::CameraStream RecordingReader::OpenCamera(int camera, int threads) const {
  CameraStream s;
  s.complete_ = info_.complete;
  s.options_ = options_;
  s.camera_name_ = info_.cameras.at(camera).name;
  for (const auto& r : rows_)
    if (r.camera == camera) s.rows_.push_back(r);
  const auto& c = info_.cameras.at(camera);
  bool any_video = false;
  for (const auto& r : s.rows_) any_video = any_video || r.video;
  // A video without a frame does not open (and has nothing to read).
  if (!c.video.empty() && any_video) {
    s.video_path_ = dir_ + "/" + c.video;
    s.video_ = std::make_unique<VideoReader>(s.video_path_, threads);
    if (s.video_->width() != c.width || s.video_->height() != c.height)
      throw InputError(s.video_path_ + ": video of camera '" + c.name + "' is " +
                       std::to_string(s.video_->width()) + "x" +
                       std::to_string(s.video_->height()) + ", session.yaml says " +
                       std::to_string(c.width) + "x" + std::to_string(c.height));
  }
  return s;
}

bool RecordingReader::CameraStream::Next(FrameRow* row, std::vector<uint8_t>* image) {
  if (next_ >= rows_.size()) return false;
  *row = rows_[next_++];
  row->ok = row->ok && row->video && video_;
  if (row->ok) {
    std::vector<uint8_t> scratch;
    std::vector<uint8_t>* dst = image != nullptr ? image : &scratch;
    dst->resize(static_cast<size_t>(video_->width()) * video_->height());
    const std::string frame =
        "frame " + std::to_string(row->frame) + " of camera '" + camera_name_ + "'";
    bool read = false;
    try {
      read = video_->Read(dst->data());
    } catch (const InputError& e) {
      // A damaged image (a slice whose checksum fails): the ones after it still decode.
      const std::string what = std::string(e.what()) + ": the image of " + frame;
      if (!options_.allow_incomplete) throw InputError(what + kAllowHint);
      Skip(what + " is left out (its observations are in blobs.csv: --from-blobs)");
      row->ok = false;
      return true;
    }
    if (!read) {
      if (complete_ && !options_.allow_incomplete)
        throw InputError(video_path_ + ": video ends before " + frame + kAllowHint);
      // An incomplete recording's video may end early (the rows were not checked against it).
      Skip(video_path_ + ": video ends before " + frame +
           ": its images from there on are left out");
      video_.reset();
      row->ok = false;
    }
  }
  return true;
}

void RecordingReader::CameraStream::Skip(const std::string& what) const {
  ReportSkip(options_, what);
}

}  // namespace yubi

// yubi detect: the session's blob detection on saved frames (a folder of images, a video, or a
// recording's images or marker regions), one CSV row per blob, optionally the frames with their
// blobs drawn: what a user runs on a first frame from a new camera. yubi calibrate mask: each
// camera's mask of static reflections, learned from a recording of the empty volume.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "capture/recording.h"
#include "capture/regions.h"
#include "server/config.h"
#include "tools/yubi/commands.h"
#include "tracking/blob_detector.h"
#include "tracking/recording_observations.h"
#include "util/error.h"

namespace yubi::tools {
namespace {

namespace fs = std::filesystem;

struct DetectArgs {
  std::string images, video, recording, config, camera, out, annotate, threshold;
  bool from_regions = false;
  bool allow_incomplete = false;
  bool quiet = false;
};

bool IsImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  for (const char* e : {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".pnm"})
    if (ext == e) return true;
  return false;
}

// The frames to detect on, one at a time: `name` is the file name, the frame number of a video, or
// `camera:frame` of a recording (camera by camera, its ok frames in order). A recording's frame
// from its marker regions comes with the background and noise the live detection measured.
class FrameSource {
 public:
  explicit FrameSource(const DetectArgs& a) {
    if (!a.recording.empty()) {
      RecordingReader::Options ro;
      ro.allow_incomplete = a.allow_incomplete;
      rec_ = std::make_unique<RecordingReader>(RecordingReader::Open(a.recording, ro));
      from_regions_ = a.from_regions;
      if (from_regions_ && !rec_->has_regions())
        throw InputError(a.recording + ": the recording has no marker regions (cam<N>.regions)");
      if (!from_regions_ && !rec_->has_video())
        throw InputError(a.recording +
                         ": the recording has no video; detect on its marker regions with "
                         "--from-regions");
      for (size_t c = 0; c < rec_->info().cameras.size(); ++c)
        if (a.camera.empty() || rec_->info().cameras[c].name == a.camera)
          cameras_.push_back(static_cast<int>(c));
      if (cameras_.empty())
        throw InputError(a.recording + ": the recording has no camera '" + a.camera + "'");
    } else if (!a.images.empty()) {
      for (const auto& e : fs::directory_iterator(a.images))
        if (e.is_regular_file() && IsImageFile(e.path())) files_.push_back(e.path());
      std::sort(files_.begin(), files_.end());
      if (files_.empty())
        throw InputError(a.images + ": no image files (png, jpg, bmp, tif, pgm) in the folder");
    } else {
      video_path_ = a.video;
      if (!video_.open(a.video)) throw InputError(a.video + ": cannot be opened as a video");
    }
  }
  // The recording's camera of the last frame (-1 for images and videos).
  int camera() const { return rec_ && at_ < cameras_.size() ? cameras_[at_] : -1; }
  // Set for a frame of marker regions: its background and noise.
  bool given_background() const { return from_regions_; }
  float background() const { return region_.background; }
  float noise() const { return region_.noise; }

  bool Next(std::string* name, cv::Mat* grey) {
    if (rec_) return NextOfRecording(name, grey);
    if (!files_.empty() || video_path_.empty()) {
      if (next_ >= files_.size()) return false;
      const fs::path p = files_[next_++];
      *grey = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
      if (grey->empty()) throw InputError(p.string() + ": cannot be read as an image");
      *name = p.filename().string();
      return true;
    }
    cv::Mat frame;
    if (!video_.read(frame) || frame.empty()) return false;
    if (frame.channels() == 1) {
      *grey = frame;
    } else {
      cv::cvtColor(frame, *grey, frame.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
    }
    if (grey->depth() != CV_8U) grey->convertTo(*grey, CV_8U);
    *name = std::to_string(next_++);
    return true;
  }

 private:
  bool NextOfRecording(std::string* name, cv::Mat* grey) {
    while (at_ < cameras_.size()) {
      const int c = cameras_[at_];
      const RecordingCamera& cam = rec_->info().cameras[c];
      if (!opened_) {
        if (from_regions_) {
          regions_ = std::make_unique<RegionReader>(rec_->OpenRegions(c));
          image_.assign(static_cast<size_t>(cam.width) * cam.height, 0);
          region_ = RegionFrame();
        } else {
          stream_ = std::make_unique<RecordingReader::CameraStream>(rec_->OpenCamera(c, 2));
        }
        opened_ = true;
      }
      bool got = false;
      int64_t frame = 0;
      if (from_regions_) {
        region_.Clear(image_.data(), cam.width, cam.height, cam.width, 0);
        RegionFrame next;
        got = regions_->Next(&next);
        if (got) {
          region_ = std::move(next);
          if (!region_.Paint(image_.data(), cam.width, cam.height, cam.width))
            throw InputError(regions_->path() + ": frame " + std::to_string(region_.frame) +
                             ": regions do not fit the " + std::to_string(cam.width) + "x" +
                             std::to_string(cam.height) + " image");
          frame = region_.frame;
        }
      } else {
        FrameRow row;
        while ((got = stream_->Next(&row, &image_)) && !row.ok) {
        }
        frame = row.frame;
      }
      if (got) {
        *grey = cv::Mat(cam.height, cam.width, CV_8UC1, image_.data());
        *name = cam.name + ":" + std::to_string(frame);
        return true;
      }
      ++at_;
      opened_ = false;
      regions_.reset();
      stream_.reset();
    }
    return false;
  }

  std::vector<fs::path> files_;
  std::string video_path_;
  cv::VideoCapture video_;
  size_t next_ = 0;
  // A recording: its cameras to read, the one being read (at_) from its video or its regions.
  std::unique_ptr<RecordingReader> rec_;
  bool from_regions_ = false;
  std::vector<int> cameras_;
  size_t at_ = 0;
  bool opened_ = false;
  std::unique_ptr<RecordingReader::CameraStream> stream_;
  std::unique_ptr<RegionReader> regions_;
  RegionFrame region_;
  std::vector<uint8_t> image_;
};

void Annotate(const cv::Mat& grey, const std::vector<Observation>& blobs, const fs::path& path) {
  cv::Mat img;
  cv::cvtColor(grey, img, cv::COLOR_GRAY2BGR);
  for (size_t i = 0; i < blobs.size(); ++i) {
    const Observation& o = blobs[i];
    const cv::Scalar colour = (o.flags & Observation::kSplit)       ? cv::Scalar(0, 0, 255)
                              : (o.flags & Observation::kSaturated) ? cv::Scalar(0, 200, 255)
                                                                    : cv::Scalar(0, 255, 0);
    const double r = std::sqrt(std::max(1.0f, o.area) / M_PI) + 4;
    // Drawn with 4 bits of sub-pixel precision, so the circle is centred on the centroid.
    const cv::Point c(static_cast<int>(std::lround(o.x * 16)),
                      static_cast<int>(std::lround(o.y * 16)));
    cv::circle(img, c, static_cast<int>(std::lround(r * 16)), colour, 1, cv::LINE_AA, 4);
    cv::putText(img, std::to_string(i),
                cv::Point(static_cast<int>(o.x + r + 2), static_cast<int>(o.y)),
                cv::FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv::LINE_AA);
  }
  if (!cv::imwrite(path.string(), img)) throw InputError(path.string() + ": cannot be written");
}

void RunDetect(const DetectArgs& a) {
  if (int(!a.images.empty()) + int(!a.video.empty()) + int(!a.recording.empty()) != 1)
    throw InputError(
        "give the frames with exactly one of --images DIR, --video FILE and --recording DIR");
  if (a.from_regions && a.recording.empty())
    throw InputError("--from-regions reads a recording's marker regions: give --recording DIR");
  if (a.allow_incomplete && a.recording.empty())
    throw InputError("--allow-incomplete reads a recording: give --recording DIR");
  BlobDetectorOptions options;
  // Masks by camera name: the --camera's for images and a video, every camera's of the config that
  // has one for a recording.
  std::map<std::string, std::shared_ptr<BlobMask>> masks;
  if (!a.config.empty()) {
    const Config config = Config::Load(a.config);
    options = config.detection;
    if (!a.camera.empty() && a.recording.empty()) {
      const CameraConfig* cc = nullptr;
      for (const auto& c : config.cameras)
        if (c.name == a.camera) cc = &c;
      if (cc == nullptr)
        throw InputError(a.config + ": no camera '" + a.camera + "' in its cameras");
    }
    for (const auto& c : config.cameras)
      if (!c.mask.empty() &&
          (a.recording.empty() ? c.name == a.camera : a.camera.empty() || c.name == a.camera))
        masks[c.name] = std::make_shared<BlobMask>(BlobMask::Load(c.mask));
  } else if (!a.camera.empty() && a.recording.empty()) {
    throw InputError("--camera needs --config (the camera's mask comes from the session config)");
  }
  if (!a.threshold.empty()) {
    if (const std::string e = options.SetThreshold(a.threshold); !e.empty())
      throw InputError("--threshold: " + e);
  }
  if (const std::string e = options.Check(); !e.empty()) throw InputError("detection: " + e);
  if (!a.annotate.empty()) {
    std::error_code ec;
    fs::create_directories(a.annotate, ec);
    if (ec) throw InputError(a.annotate + ": cannot create the folder: " + ec.message());
  }
  std::ofstream csv(a.out, std::ios::trunc);
  if (!csv) throw InputError(a.out + ": cannot be written");
  csv << "image,x,y,area,peak,roundness,flags,threshold,background,noise\n";
  char line[256];
  FrameSource source(a);
  BlobDetector detector(options);
  std::vector<Observation> blobs;
  std::string name;
  cv::Mat grey;
  int64_t frames = 0, total = 0;
  std::vector<int> counts;
  while (source.Next(&name, &grey)) {
    const std::string camera = name.substr(0, source.camera() >= 0 ? name.rfind(':') : 0);
    const auto m = masks.find(source.camera() >= 0 ? camera : a.camera);
    const BlobMask* mask = m == masks.end() ? nullptr : m->second.get();
    if (mask && (mask->width() != grey.cols || mask->height() != grey.rows))
      throw InputError(name + ": " + std::to_string(grey.cols) + "x" + std::to_string(grey.rows) +
                       ", but camera '" + m->first + "''s mask is " +
                       std::to_string(mask->width()) + "x" + std::to_string(mask->height()));
    const cv::Mat img = grey.isContinuous() ? grey : grey.clone();
    if (source.given_background()) {
      // The live detection's background and noise of the whole image: the regions hold only the
      // windows around its blobs.
      detector.DetectWithBackground(img.data, img.cols, img.rows, static_cast<int>(img.step),
                                    source.background(), source.noise(), &blobs, mask);
    } else {
      detector.Detect(img.data, img.cols, img.rows, static_cast<int>(img.step), &blobs, mask);
    }
    const DetectionStats& st = detector.stats();
    for (const Observation& o : blobs) {
      std::snprintf(line, sizeof(line), ",%.4f,%.4f,%.0f,%.1f,%.3f,%d,%d,%.2f,%.2f\n", o.x, o.y,
                    o.area, o.peak, o.roundness, int(o.flags), st.threshold, st.background,
                    st.noise);
      csv << name << line;
    }
    if (!a.quiet && !a.images.empty())
      std::printf(
          "%s: %zu blobs (threshold %d: background %.1f, noise %.2f; rejected %d area, %d "
          "shape, %d contrast, %d mask, %d over max_blobs%s)\n",
          name.c_str(), blobs.size(), st.threshold, st.background, st.noise, st.rejected_area,
          st.rejected_shape, st.rejected_contrast, st.rejected_mask, st.dropped_over_max,
          st.run_limit_hit ? "; too much light: partial" : "");
    if (!a.annotate.empty()) {
      const std::string number = source.camera() >= 0 ? name.substr(name.rfind(':') + 1) : name;
      const std::string stem =
          !a.images.empty() ? fs::path(name).stem().string()
                            : (source.camera() >= 0 ? camera + "_" : std::string()) + "frame_" +
                                  std::string(6 - std::min<size_t>(6, number.size()), '0') + number;
      Annotate(img, blobs, fs::path(a.annotate) / (stem + ".png"));
    }
    counts.push_back(static_cast<int>(blobs.size()));
    total += static_cast<int64_t>(blobs.size());
    ++frames;
  }
  csv.flush();
  if (!csv) throw InputError(a.out + ": write failed");
  const std::string input = !a.recording.empty() ? a.recording
                            : a.video.empty()    ? a.images
                                                 : a.video;
  if (frames == 0) throw InputError(input + ": no frame could be read");
  std::sort(counts.begin(), counts.end());
  std::printf("detected %lld blobs in %lld %s (per frame: min %d, median %d, max %d) -> %s\n",
              static_cast<long long>(total), static_cast<long long>(frames),
              !a.recording.empty()
                  ? (a.from_regions ? "recorded frames' marker regions" : "recorded frames")
              : a.images.empty() ? "video frames"
                                 : "images",
              counts.front(), counts[counts.size() / 2], counts.back(), a.out.c_str());
}

struct MaskArgs {
  std::string recording, out;
  float grow = 4;
  bool from_blobs = false;
  bool from_regions = false;
  bool allow_incomplete = false;
};

void RunMask(const MaskArgs& a) {
  RecordingReader::Options ro;
  ro.allow_incomplete = a.allow_incomplete;
  const RecordingReader rec = RecordingReader::Open(a.recording, ro);
  const SessionInfo& info = rec.info();
  std::vector<std::vector<std::vector<Observation>>> seen(info.cameras.size());
  RecordingObservationOptions oo;
  oo.source = ReplaySource(rec, a.from_blobs, a.from_regions);
  oo.progress = "mask";
  ForEachRecordingFrameSet(
      rec, CamerasOfRecording(info), oo,
      [&](int64_t, int64_t, const std::vector<const std::vector<Observation>*>& obs) {
        for (size_t c = 0; c < obs.size(); ++c)
          if (obs[c] != nullptr) seen[c].push_back(*obs[c]);
      });
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) throw InputError(a.out + ": cannot create the folder: " + ec.message());
  std::printf(
      "masks of static reflections from %s (%lld frame sets); add to the config's cameras:\n",
      a.recording.c_str(), static_cast<long long>(rec.frame_count()));
  for (size_t c = 0; c < info.cameras.size(); ++c) {
    BlobMask mask(info.cameras[c].width, info.cameras[c].height);
    mask.Learn(seen[c], a.grow);
    size_t spots = 0;
    for (const auto& frame : seen[c]) spots = std::max(spots, frame.size());
    const std::string path = (fs::path(a.out) / (info.cameras[c].name + ".png")).string();
    mask.Save(path);
    size_t ignored = 0;
    for (uint8_t v : mask.data()) ignored += v == 0;
    std::printf(
        "  - {name: %s, mask: %s}   # up to %zu reflections a frame, %.3f %% of the image "
        "ignored\n",
        info.cameras[c].name.c_str(), path.c_str(), spots,
        100.0 * ignored / std::max<size_t>(1, mask.data().size()));
  }
}

}  // namespace

void AddDetectCommand(CLI::App& app) {
  auto a = std::make_shared<DetectArgs>();
  CLI::App* cmd = app.add_subcommand(
      "detect", "The session's blob detection on saved frames: one CSV row per blob");
  cmd->add_option("--images", a->images,
                  "Folder of frames (png, jpg, bmp, tif, pgm; grey or colour)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--video", a->video, "A video (any format OpenCV reads; frames numbered from 0)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--recording", a->recording,
                  "A recording: its cameras' images (rows named camera:frame)")
      ->check(CLI::ExistingDirectory);
  cmd->add_flag("--from-regions", a->from_regions,
                "With --recording: detect on its marker regions (every frame), not its video");
  cmd->add_flag("--allow-incomplete", a->allow_incomplete,
                "With --recording: read one whose writer did not finish (a crash): what it holds");
  cmd->add_option("--config", a->config, "Session config whose detection options to use")
      ->check(CLI::ExistingFile);
  cmd->add_option("--camera", a->camera,
                  "With --config: the camera whose mask to apply; with --recording: the one camera "
                  "to read");
  cmd->add_option("--threshold", a->threshold, "auto (default) or a fixed grey level 0-254");
  cmd->add_option("--out", a->out, "CSV: image,x,y,area,peak,roundness,flags,threshold,...")
      ->required();
  cmd->add_option("--annotate", a->annotate, "Folder for the frames with their blobs drawn (PNG)");
  cmd->add_flag("--quiet", a->quiet, "No line per image");
  cmd->callback([a] { RunDetect(*a); });
}

void AddCalibrateMaskCommand(CLI::App* calibrate) {
  auto a = std::make_shared<MaskArgs>();
  CLI::App* cmd = calibrate->add_subcommand(
      "mask", "Each camera's mask of static reflections, from a recording of the empty volume");
  cmd->add_option("--recording", a->recording, "Recording of the empty volume (yubi record)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", a->out, "Folder for the masks (<camera>.png: white = use)")->required();
  cmd->add_option("--grow", a->grow, "Pixels added around every reflection")
      ->check(CLI::Range(0.0, 100.0));
  auto* blobs =
      cmd->add_flag("--from-blobs", a->from_blobs, "Use the recording's blobs.csv, not its video");
  cmd->add_flag("--from-regions", a->from_regions,
                "Detect on the recording's marker regions (every frame), not its video")
      ->excludes(blobs);
  cmd->add_flag("--allow-incomplete", a->allow_incomplete,
                "Read a recording whose writer did not finish (a crash): what it holds");
  cmd->callback([a] { RunMask(*a); });
}

}  // namespace yubi::tools

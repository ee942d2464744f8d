#include "tracking/recording_observations.h"

#include <algorithm>
#include <climits>
#include <random>

#include "util/error.h"
#include "util/progress.h"
#include "util/thread_pool.h"

namespace yubi {

const char* ObservationSourceName(ObservationSource s) {
  switch (s) {
    case ObservationSource::kAuto:
      return "auto";
    case ObservationSource::kBlobs:
      return "blobs.csv";
    case ObservationSource::kVideo:
      return "video";
    case ObservationSource::kTruth:
      return "ground truth";
    case ObservationSource::kRegions:
      return "marker regions";
  }
  return "?";
}

Rig RigOfRecordingCameras(const Rig& full, const SessionInfo& info, const std::string& rig_source) {
  Rig rig;
  rig.quality = full.quality;
  for (const auto& c : info.cameras) {
    const PinholeCamera* cam = full.Get(c.name);
    if (cam == nullptr)
      throw InputError(rig_source + ": the rig has no camera '" + c.name + "' of the recording");
    if (cam->width != c.width || cam->height != c.height)
      throw InputError(rig_source + ": camera '" + c.name + "' is " + std::to_string(cam->width) +
                       "x" + std::to_string(cam->height) + " in the rig but " +
                       std::to_string(c.width) + "x" + std::to_string(c.height) +
                       " in the recording");
    rig.cameras.push_back(*cam);
    auto q = full.camera_quality.find(c.name);
    if (q != full.camera_quality.end()) rig.camera_quality[c.name] = q->second;
  }
  return rig;
}

Rig RigForRecording(const RecordingReader& rec, const std::string& rig_path) {
  const std::string session = rec.dir() + "/session.yaml";
  if (rig_path.empty() && !rec.info().rig)
    throw InputError(session + ": the recording has no rig; give one with --rig");
  const Rig full = rig_path.empty() ? *rec.info().rig : Rig::Load(rig_path);
  return RigOfRecordingCameras(full, rec.info(), rig_path.empty() ? session : rig_path);
}

Rig CamerasOfRecording(const SessionInfo& info) {
  Rig rig;
  for (const RecordingCamera& c : info.cameras) {
    PinholeCamera cam;
    cam.name = c.name;
    cam.width = c.width;
    cam.height = c.height;
    rig.cameras.push_back(cam);
  }
  return rig;
}

ObservationSource ReplaySource(const RecordingReader& rec, bool from_blobs, bool from_regions) {
  if (from_blobs && from_regions)
    throw InputError(rec.dir() + ": replay either the observations or the marker regions");
  if (from_regions && !rec.has_regions())
    throw InputError(rec.dir() + ": the recording has no marker regions to replay");
  if (from_regions) return ObservationSource::kRegions;
  // A video that keeps only some frames (decimated, or cut by a crash) has no image of the others:
  // the marker regions and the 2-D observations have them all.
  const bool video_short = !rec.has_video() || !rec.video_complete();
  if (!from_blobs && video_short && rec.has_regions()) return ObservationSource::kRegions;
  const bool blobs = from_blobs || video_short;
  if (blobs && !rec.has_blobs())
    throw InputError(rec.dir() + ": the recording has " +
                     (rec.has_video() ? "no blobs.csv" : "neither video nor blobs.csv") +
                     " to replay");
  return blobs ? ObservationSource::kBlobs : ObservationSource::kVideo;
}

void SetTimeAlignmentFromSync(const FrameSyncOptions& sync, RecordingObservationOptions* o) {
  if (sync.mode == FrameSyncOptions::Mode::kFrameId) {
    o->time_alignment = TimeAlignment::kNone;
    return;
  }
  o->time_alignment = sync.interpolate ? TimeAlignment::kInterpolate : TimeAlignment::kTolerance;
  if (!sync.interpolate) o->time_tolerance_ns = sync.tolerance_ns;
  o->match_px = sync.interpolate_match_px;
  o->max_gap_ns = sync.interpolate_max_gap_ns;
}

namespace {

// Brings the cameras of each used frame set to the set's time and hands it on. Raw frames come in
// frame order; with interpolation the frame before each used one comes too, and is kept.
class TimeAligner {
 public:
  TimeAligner(const RecordingObservationOptions& o, std::vector<std::vector<int64_t>> ts,
              const std::vector<int64_t>& set_ts, const RecordingFrameSetFn& fn)
      : o_(o),
        ts_(std::move(ts)),
        set_ts_(set_ts),
        fn_(fn),
        n_(ts_.size()),
        prev_(n_),
        out_(n_),
        ptrs_(n_) {}

  bool Needs(int64_t f, bool used) const {
    return used || (o_.time_alignment == TimeAlignment::kInterpolate && UsedNext(f));
  }
  std::function<bool(int64_t)> UsedNext;  // is frame f + 1 used

  void Raw(int64_t f, bool used, const std::vector<const std::vector<Observation>*>& obs) {
    if (used) Align(f, obs);
    if (o_.time_alignment == TimeAlignment::kInterpolate) {
      prev_frame_ = f;
      for (size_t c = 0; c < n_; ++c) {
        prev_ok_[c] = obs[c] != nullptr;
        if (obs[c]) prev_[c] = *obs[c];
      }
    }
  }

 private:
  void Align(int64_t f, const std::vector<const std::vector<Observation>*>& obs) {
    if (o_.time_alignment == TimeAlignment::kNone) {
      fn_(f, set_ts_[f], obs);
      return;
    }
    int64_t t0 = INT64_MAX;
    for (size_t c = 0; c < n_; ++c)
      if (obs[c] && ts_[c][f] >= 0) t0 = std::min(t0, ts_[c][f]);
    for (size_t c = 0; c < n_; ++c) {
      ptrs_[c] = nullptr;
      if (!obs[c] || ts_[c][f] < 0) continue;
      const int64_t t = ts_[c][f];
      if (t == t0) {
        ptrs_[c] = obs[c];
        continue;
      }
      if (o_.time_alignment == TimeAlignment::kInterpolate && prev_frame_ == f - 1 && prev_ok_[c] &&
          f > 0 && ts_[c][f - 1] >= 0 && ts_[c][f - 1] <= t0 &&
          t - ts_[c][f - 1] <= o_.max_gap_ns) {
        InterpolateObservations(prev_[c], ts_[c][f - 1], *obs[c], t, t0, o_.match_px, &out_[c],
                                /*keep_unmatched=*/false);
        ptrs_[c] = &out_[c];
      } else if (t - t0 <= o_.time_tolerance_ns) {
        ptrs_[c] = obs[c];
      }
    }
    fn_(f, set_ts_[f], ptrs_);
  }

  const RecordingObservationOptions& o_;
  std::vector<std::vector<int64_t>> ts_;  // [camera][frame], −1: no row
  const std::vector<int64_t>& set_ts_;    // [frame]: the frame set's time
  const RecordingFrameSetFn& fn_;
  size_t n_;
  int64_t prev_frame_ = -2;
  std::vector<std::vector<Observation>> prev_, out_;
  std::vector<uint8_t> prev_ok_ = std::vector<uint8_t>(n_, 0);
  std::vector<const std::vector<Observation>*> ptrs_;
};

// The true markers (by label) at time t, linearly from frame f and its neighbour.
std::vector<TruthRow> TruthAt(const std::vector<std::vector<TruthRow>>& truth, int64_t f,
                              int64_t t) {
  std::vector<TruthRow> rows = truth[f];
  if (rows.empty()) return rows;
  const int64_t tf = rows[0].timestamp_ns;
  const int64_t last = static_cast<int64_t>(truth.size()) - 1;
  // The neighbour on t's side, or (at either end of the recording) the other one, extrapolating.
  int64_t g = t > tf ? f + 1 : f - 1;
  if (g < 0 || g > last || truth[g].empty()) g = 2 * f - g;
  if (t == tf || g < 0 || g > last || truth[g].empty()) return rows;
  const int64_t tg = truth[g][0].timestamp_ns;
  if (tg == tf) return rows;
  const double w = static_cast<double>(t - tf) / static_cast<double>(tg - tf);
  for (TruthRow& r : rows)
    for (const TruthRow& q : truth[g])
      if (q.label == r.label) r.position += w * (q.position - r.position);
  return rows;
}

}  // namespace

ObservationSource ForEachRecordingFrameSet(const RecordingReader& rec, const Rig& rig,
                                           const RecordingObservationOptions& o,
                                           const RecordingFrameSetFn& fn) {
  const SessionInfo& info = rec.info();
  const size_t n = rig.cameras.size();
  // rig camera → recording camera
  std::vector<int> rec_cam(n);
  for (size_t c = 0; c < n; ++c) {
    const PinholeCamera& cam = rig.cameras[c];
    rec_cam[c] = info.FindCamera(cam.name);
    if (rec_cam[c] < 0)
      throw InputError(rec.dir() + ": the recording has no camera '" + cam.name + "'");
    const RecordingCamera& rc = info.cameras[rec_cam[c]];
    if (rc.width != cam.width || rc.height != cam.height)
      throw InputError(rec.dir() + ": camera '" + cam.name + "' is " + std::to_string(rc.width) +
                       "x" + std::to_string(rc.height) + " in the recording but " +
                       std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                       " in the rig");
  }
  ObservationSource src = o.source;
  if (src == ObservationSource::kAuto)
    src = rec.has_blobs()   ? ObservationSource::kBlobs
          : rec.has_video() ? ObservationSource::kVideo
          : rec.has_truth() ? ObservationSource::kTruth
                            : ObservationSource::kAuto;
  if (src == ObservationSource::kAuto)
    throw InputError(rec.dir() +
                     ": the recording has no blobs.csv, video or ground truth to read "
                     "observations from");
  if (src == ObservationSource::kBlobs && !rec.has_blobs())
    throw InputError(rec.dir() + ": the recording has no blobs.csv");
  if (src == ObservationSource::kVideo && !rec.has_video())
    throw InputError(rec.dir() + ": the recording has no video");
  if (src == ObservationSource::kTruth && (!rec.has_truth() || !info.rig))
    throw InputError(rec.dir() + ": the recording has no ground truth (and rig) to project");
  if (src == ObservationSource::kRegions && !rec.has_regions())
    throw InputError(rec.dir() + ": the recording has no marker regions");

  const int step = std::max(1, o.frame_step);
  const int64_t n_frames = rec.frame_count();
  // The used frame sets: every step-th, at most max_frames of them.
  int64_t last_used = n_frames <= 0 ? -1 : ((n_frames - 1) / step) * step;
  if (o.max_frames >= 0) last_used = std::min(last_used, (o.max_frames - 1) * step);
  auto used = [&](int64_t f) { return f >= 0 && f <= last_used && f % step == 0; };
  const int64_t end = std::min(n_frames, last_used + 1);
  std::vector<std::vector<Observation>> obs(n);
  std::vector<const std::vector<Observation>*> ptrs(n);
  // Which frames each camera delivered, and when.
  std::vector<std::vector<uint8_t>> ok(n, std::vector<uint8_t>(n_frames, 0));
  std::vector<std::vector<int64_t>> ts(n, std::vector<int64_t>(n_frames, -1));
  for (const FrameRow& r : rec.rows())
    for (size_t c = 0; c < n; ++c)
      if (r.camera == rec_cam[c] && r.frame >= 0 && r.frame < n_frames) {
        ok[c][r.frame] = r.ok;
        ts[c][r.frame] = r.timestamp_ns;
      }
  // A frame set's time: its earliest ok camera's; with none, its earliest row's; with no row, 0.
  std::vector<int64_t> set_ts(std::max<int64_t>(n_frames, 0), 0);
  for (int64_t f = 0; f < n_frames; ++f) {
    int64_t t_ok = INT64_MAX, t_any = INT64_MAX;
    for (size_t c = 0; c < n; ++c) {
      if (ts[c][f] < 0) continue;
      t_any = std::min(t_any, ts[c][f]);
      if (ok[c][f]) t_ok = std::min(t_ok, ts[c][f]);
    }
    set_ts[f] = t_ok != INT64_MAX ? t_ok : t_any != INT64_MAX ? t_any : 0;
  }
  TimeAligner aligner(
      o, o.time_alignment == TimeAlignment::kNone ? std::vector<std::vector<int64_t>>(n) : ts,
      set_ts, fn);
  aligner.UsedNext = [&](int64_t f) { return used(f + 1); };
  Progress progress(o.progress + " " + rec.dir(), n_frames);

  if (src == ObservationSource::kBlobs) {
    const auto blobs = rec.ReadBlobs();
    for (int64_t f = 0; f < end; ++f) {
      if (!aligner.Needs(f, used(f))) continue;
      for (size_t c = 0; c < n; ++c) {
        ptrs[c] = nullptr;
        if (!ok[c][f] || static_cast<size_t>(f) >= blobs.size()) continue;
        obs[c] = blobs[f][rec_cam[c]];
        ptrs[c] = &obs[c];
      }
      aligner.Raw(f, used(f), ptrs);
      progress.Update(f + 1);
    }
  } else if (src == ObservationSource::kTruth) {
    const auto truth = rec.ReadTruth();
    const Rig& true_rig = *info.rig;
    std::vector<const PinholeCamera*> true_cam(n);
    for (size_t c = 0; c < n; ++c) {
      true_cam[c] = true_rig.Get(rig.cameras[c].name);
      if (true_cam[c] == nullptr)
        throw InputError(rec.dir() + "/session.yaml: the recording's rig has no camera '" +
                         rig.cameras[c].name + "' to project the ground truth through");
    }
    std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ull + 5);
    std::normal_distribution<double> noise(0.0, o.truth_noise_px);
    for (int64_t f = 0; f < end; ++f) {
      if (!aligner.Needs(f, used(f))) continue;
      for (size_t c = 0; c < n; ++c) {
        obs[c].clear();
        ptrs[c] = ok[c][f] ? &obs[c] : nullptr;
      }
      if (static_cast<size_t>(f) < truth.size()) {
        for (size_t c = 0; c < n; ++c) {
          if (ptrs[c] == nullptr) continue;
          // What camera c saw: the markers at its own frame time.
          const std::vector<TruthRow> rows = ts[c][f] >= 0 ? TruthAt(truth, f, ts[c][f]) : truth[f];
          for (const TruthRow& row : rows) {
            bool visible = false;
            for (const auto& name : row.visible_cameras)
              visible = visible || name == rig.cameras[c].name;
            Eigen::Vector2d uv;
            if (!visible || !true_cam[c]->Project(row.position, &uv)) continue;
            Observation ob;
            ob.x = static_cast<float>(uv.x() + (o.truth_noise_px > 0 ? noise(rng) : 0.0));
            ob.y = static_cast<float>(uv.y() + (o.truth_noise_px > 0 ? noise(rng) : 0.0));
            ob.area = 20;
            ob.peak = 200;
            obs[c].push_back(ob);
          }
        }
      }
      aligner.Raw(f, used(f), ptrs);
      progress.Update(f + 1);
    }
  } else if (src == ObservationSource::kRegions) {
    // Each camera's image painted with its frame's regions (0 elsewhere), detected with the
    // background and noise measured live: the live observations again, or those of other options.
    std::vector<RegionReader> readers;
    for (size_t c = 0; c < n; ++c) readers.push_back(rec.OpenRegions(rec_cam[c]));
    std::vector<RegionFrame> next(n), painted(n);
    std::vector<uint8_t> have(n, 0), done(n, 0);
    std::vector<std::vector<uint8_t>> images(n);
    for (size_t c = 0; c < n; ++c)
      images[c].assign(static_cast<size_t>(rig.cameras[c].width) * rig.cameras[c].height, 0);
    std::vector<BlobDetector> detectors(n, BlobDetector(o.detector));
    ThreadPool pool(std::max(1, o.threads));
    for (int64_t f = 0; f < end; ++f) {
      const bool use = aligner.Needs(f, used(f));
      pool.ParallelFor(static_cast<int>(n), [&](int c) {
        ptrs[c] = nullptr;
        const int w = rig.cameras[c].width, h = rig.cameras[c].height;
        // The records come in frame order; a frame without a record (its row cut by a crash, or
        // its regions not flushed) has none to detect on.
        while (!done[c] && (!have[c] || next[c].frame < f)) {
          have[c] = readers[c].Next(&next[c]);
          if (!have[c]) done[c] = 1;
        }
        if (!have[c] || next[c].frame != f) return;
        have[c] = 0;
        if (!ok[c][f] || !use) return;
        painted[c].Clear(images[c].data(), w, h, w, 0);
        std::swap(painted[c], next[c]);
        if (!painted[c].Paint(images[c].data(), w, h, w))
          throw InputError(readers[c].path() + ": frame " + std::to_string(f) +
                           ": regions do not fit the image");
        detectors[c].DetectWithBackground(images[c].data(), w, h, w, painted[c].background,
                                          painted[c].noise, &obs[c]);
        ptrs[c] = &obs[c];
      });
      if (!use) continue;
      aligner.Raw(f, used(f), ptrs);
      progress.Update(f + 1);
    }
  } else {
    std::vector<RecordingReader::CameraStream> streams;
    for (size_t c = 0; c < n; ++c) streams.push_back(rec.OpenCamera(rec_cam[c]));
    std::vector<FrameRow> pending(n);
    std::vector<uint8_t> have(n, 0), done(n, 0);
    std::vector<std::vector<uint8_t>> images(n);
    std::vector<BlobDetector> detectors(n, BlobDetector(o.detector));
    ThreadPool pool(std::max(1, o.threads));
    for (int64_t f = 0; f < end; ++f) {
      const bool use = aligner.Needs(f, used(f));
      pool.ParallelFor(static_cast<int>(n), [&](int c) {
        ptrs[c] = nullptr;
        // Every frame is decoded (the videos are sequential); only needed ones are detected.
        while (!done[c] && (!have[c] || pending[c].frame < f)) {
          have[c] = streams[c].Next(&pending[c], &images[c]);
          if (!have[c]) done[c] = 1;
        }
        if (have[c] && pending[c].frame == f) {
          if (pending[c].ok && use) {
            const PinholeCamera& cam = rig.cameras[c];
            detectors[c].Detect(images[c].data(), cam.width, cam.height, cam.width, &obs[c]);
            ptrs[c] = &obs[c];
          }
          have[c] = 0;
        }
      });
      if (!use) continue;
      aligner.Raw(f, used(f), ptrs);
      progress.Update(f + 1);
    }
  }
  progress.Finish();
  return src;
}

ObservationSource ForEachRecordingFrame(const RecordingReader& rec, const Rig& rig,
                                        const RecordingObservationOptions& options,
                                        const RecordingFrameFn& fn) {
  return ForEachRecordingFrameSet(
      rec, rig, options,
      [&](int64_t f, int64_t, const std::vector<const std::vector<Observation>*>& obs) {
        fn(f, obs);
      });
}

}  // namespace yubi

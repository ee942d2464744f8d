#include "tracking/offline_labelling.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <Eigen/Core>

namespace yubi {

double OfflineLabellingReport::accuracy() const {
  int64_t present = 0, right = 0;
  for (const Marker& m : markers) {
    present += m.present;
    right += m.right;
  }
  return present ? double(right) / double(present) : 1.0;
}

int64_t OfflineLabellingReport::longest_wrong_run() const {
  int64_t r = 0;
  for (const Marker& m : markers) r = std::max(r, m.longest_wrong_run);
  return r;
}

int64_t OfflineLabellingReport::recovery_max() const {
  int64_t r = 0;
  for (const Marker& m : markers) r = std::max(r, m.recovery_max);
  return r;
}

std::string OfflineLabellingReport::ToText() const {
  std::ostringstream os;
  os << "frames " << frames << ", points " << points << ", left unlabelled " << points_unlabelled
     << ", named backwards " << named_backwards << ", the passes disagreed on " << disagreements
     << "\n";
  size_t w = 6;
  for (const Marker& m : markers) w = std::max(w, m.label.size());
  os.setf(std::ios::fixed);
  os.precision(2);
  if (!compared) {
    os << std::left << std::setw(static_cast<int>(w)) << "marker" << std::right
       << "  labelled frames\n";
    for (const Marker& m : markers)
      os << std::left << std::setw(static_cast<int>(w)) << m.label << std::right << "  "
         << std::setw(8) << m.labelled << " (" << std::setw(6)
         << (frames ? 100.0 * double(m.labelled) / double(frames) : 0.0) << " %)\n";
    return os.str();
  }
  os << std::left << std::setw(static_cast<int>(w)) << "marker" << std::right
     << "  present   right %    wrong  unlabelled  elsewhere  wrong run  gaps  recovery max"
        "  unrecovered\n";
  for (const Marker& m : markers) {
    os << std::left << std::setw(static_cast<int>(w)) << m.label << std::right << "  "
       << std::setw(7) << m.present << "  " << std::setw(7)
       << (m.present ? 100.0 * double(m.right) / double(m.present) : 100.0) << "  " << std::setw(7)
       << m.wrong << "  " << std::setw(10) << m.unlabelled << "  " << std::setw(9)
       << m.given_elsewhere << "  " << std::setw(9) << m.longest_wrong_run << "  " << std::setw(4)
       << m.reappearances << "  " << std::setw(12) << m.recovery_max << "  " << std::setw(11)
       << m.unrecovered << "\n";
  }
  os << "right " << std::setprecision(3) << 100 * accuracy() << " %, longest wrong run "
     << longest_wrong_run() << " frames, recovery max " << recovery_max()
     << " frames, other points labelled " << others_labelled << "\n";
  return os.str();
}

namespace {

// One frame's measured points as the labeller takes them, and where each came from in the input.
struct FramePoints {
  std::vector<Point3D> pts;
  std::vector<size_t> input_of;  // [point] → index into the frame's points
  std::vector<int> truth;        // [point] → marker the input says it is, or -1
};

// The labeller over every frame in one direction: each frame's point labels and the markers it
// filled (position by marker, NaN where not filled).
struct Pass {
  std::vector<std::vector<int>> labels;              // [frame][point]
  std::vector<std::vector<Eigen::Vector3d>> filled;  // [frame][marker]
  std::vector<std::vector<char>> measured;           // [frame][marker]
};

Pass Run(const std::vector<MarkerFrame>& frames, const std::vector<FramePoints>& points,
         const MarkerSet& set, const MarkerTrackerOptions& options, bool backward) {
  MarkerTracker tracker(set, options);
  const int k = set.size();
  const size_t n = frames.size();
  Pass pass;
  pass.labels.resize(n);
  pass.filled.resize(n);
  pass.measured.resize(n);
  LabelledFrame lf;
  const int64_t mirror = n ? frames.front().frame + frames.back().frame : 0;
  for (size_t step = 0; step < n; ++step) {
    const size_t fi = backward ? n - 1 - step : step;
    // Backwards, frame numbers are mirrored so that they grow (their gaps are kept).
    const int64_t now = backward ? mirror - frames[fi].frame : frames[fi].frame;
    tracker.Update(now, points[fi].pts, &lf);
    pass.labels[fi] = lf.point_labels;
    pass.filled[fi].assign(k, Eigen::Vector3d::Constant(std::nan("")));
    pass.measured[fi].assign(k, 0);
    for (int m = 0; m < k; ++m) {
      if (lf.markers[m].state == MarkerState::kFilled) pass.filled[fi][m] = lf.markers[m].position;
      pass.measured[fi][m] = lf.markers[m].state == MarkerState::kMeasured;
    }
  }
  return pass;
}

}  // namespace

std::vector<MarkerFrame> LabelCapture(const std::vector<MarkerFrame>& frames, const MarkerSet& set,
                                      const OfflineLabellingOptions& options,
                                      OfflineLabellingReport* report) {
  const int k = set.size();
  OfflineLabellingReport r;
  r.markers.resize(k);
  for (int m = 0; m < k; ++m) r.markers[m].label = set.label(m);
  for (const MarkerFrame& f : frames) {
    for (const MarkerPoint& p : f.points)
      if (!p.filled && set.Find(p.label) >= 0) r.compared = true;
    if (r.compared) break;
  }
  std::vector<FramePoints> points(frames.size());
  std::vector<int> count(k);
  for (size_t fi = 0; fi < frames.size(); ++fi) {
    const MarkerFrame& in = frames[fi];
    FramePoints& fp = points[fi];
    std::fill(count.begin(), count.end(), 0);
    for (size_t i = 0; i < in.points.size(); ++i) {
      const MarkerPoint& p = in.points[i];
      if (p.filled || !p.position.allFinite()) continue;
      Point3D q;
      q.position = p.position;
      q.residual_mm = std::isfinite(p.residual_mm) ? p.residual_mm : 0;
      q.camera_mask = p.camera_mask;
      fp.pts.push_back(q);
      fp.input_of.push_back(i);
      const int m = set.Find(p.label);
      fp.truth.push_back(m);
      if (m >= 0) ++count[m];
    }
    // A label twice in one frame says nothing about either point.
    for (int& m : fp.truth)
      if (m >= 0 && count[m] > 1) m = -1;
  }
  // Forwards, then (both_ways) backwards: where the forward pass left a point unlabelled and the
  // backward pass named it with a label the forward pass did not give in that frame, it has that
  // label (a marker named late after a gap, or before the first labelling settled, is named from
  // the other side). Where the two disagree, the forward pass stands.
  const Pass fwd = Run(frames, points, set, options.tracker, /*backward=*/false);
  std::vector<std::vector<int>> labels = fwd.labels;
  std::vector<std::vector<char>> measured = fwd.measured;
  if (options.both_ways && !frames.empty()) {
    const Pass bwd = Run(frames, points, set, options.tracker, /*backward=*/true);
    for (size_t fi = 0; fi < frames.size(); ++fi) {
      std::vector<int>& l = labels[fi];
      for (size_t i = 0; i < l.size(); ++i) {
        const int b = bwd.labels[fi][i];
        if (l[i] >= 0 || b < 0 || measured[fi][b]) {
          r.disagreements += l[i] >= 0 && b >= 0 && b != l[i];
          continue;
        }
        l[i] = b;
        measured[fi][b] = 1;
        ++r.named_backwards;
      }
    }
  }

  std::vector<MarkerFrame> out(frames.size());
  std::vector<int> truth_point(k);
  std::vector<char> was_present(k, 0);
  std::vector<int64_t> waiting_since(k, -1), wrong_run(k, 0);
  std::vector<int> label_point(k);
  for (size_t fi = 0; fi < frames.size(); ++fi) {
    const MarkerFrame& in = frames[fi];
    const FramePoints& fp = points[fi];
    const std::vector<int>& point_labels = labels[fi];
    std::fill(label_point.begin(), label_point.end(), -1);
    for (size_t i = 0; i < point_labels.size(); ++i)
      if (point_labels[i] >= 0) label_point[point_labels[i]] = static_cast<int>(i);

    MarkerFrame& o = out[fi];
    o.frame = in.frame;
    o.timestamp_ns = in.timestamp_ns;
    o.points.reserve(fp.pts.size() + 2);
    for (size_t i = 0; i < fp.pts.size(); ++i) {
      MarkerPoint p = in.points[fp.input_of[i]];
      const int l = point_labels[i];
      p.label = l >= 0 ? set.label(l) : "unlabeled";
      r.points_unlabelled += l < 0;
      o.points.push_back(std::move(p));
    }
    for (int m = 0; m < k; ++m) {
      if (label_point[m] >= 0) ++r.markers[m].labelled;
      // A marker filled forwards but named by the backward pass is measured.
      if (label_point[m] >= 0 || !fwd.filled[fi][m].allFinite()) continue;
      MarkerPoint p;
      p.label = set.label(m);
      p.position = fwd.filled[fi][m];
      p.filled = true;
      p.source = PointSource::kPredicted;
      o.points.push_back(std::move(p));
    }
    ++r.frames;
    r.points += static_cast<int64_t>(fp.pts.size());

    if (!r.compared) continue;
    std::fill(truth_point.begin(), truth_point.end(), -1);
    for (size_t i = 0; i < fp.pts.size(); ++i) {
      if (fp.truth[i] >= 0) truth_point[fp.truth[i]] = static_cast<int>(i);
      if (fp.truth[i] < 0 && point_labels[i] >= 0) ++r.others_labelled;
    }
    for (int m = 0; m < k; ++m) {
      OfflineLabellingReport::Marker& mr = r.markers[m];
      const int tp = truth_point[m];
      const int lp = label_point[m];
      const bool present = tp >= 0;
      const int got = present ? point_labels[tp] : kUnlabeled;
      const bool elsewhere = lp >= 0 && lp != tp;
      if (present) {
        ++mr.present;
        if (got == m) {
          ++mr.right;
        } else if (got >= 0) {
          ++mr.wrong;
        } else {
          ++mr.unlabelled;
        }
      }
      mr.given_elsewhere += elsewhere;
      const bool wrong = (present && got >= 0 && got != m) || elsewhere;
      wrong_run[m] = wrong ? wrong_run[m] + 1 : 0;
      mr.longest_wrong_run = std::max(mr.longest_wrong_run, wrong_run[m]);
      const int64_t f = static_cast<int64_t>(fi);
      if (present && !was_present[m]) {
        waiting_since[m] = f;
        ++mr.reappearances;
      }
      if (waiting_since[m] >= 0 && present && got == m) {
        mr.recovery_max = std::max(mr.recovery_max, f - waiting_since[m]);
        waiting_since[m] = -1;
      }
      if (waiting_since[m] >= 0 && !present) {
        mr.recovery_max = std::max(mr.recovery_max, f - waiting_since[m]);
        ++mr.unrecovered;
        waiting_since[m] = -1;
      }
      was_present[m] = present;
    }
  }
  for (int m = 0; m < k; ++m)
    if (waiting_since[m] >= 0) {
      r.markers[m].recovery_max = std::max(r.markers[m].recovery_max,
                                           static_cast<int64_t>(frames.size()) - waiting_since[m]);
      ++r.markers[m].unrecovered;
    }
  if (report) *report = std::move(r);
  return out;
}

}  // namespace yubi

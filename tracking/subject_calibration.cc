#include "tracking/subject_calibration.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "tracking/labeler.h"
#include "util/error.h"

namespace yubi {

std::string SubjectCalibrationReport::ToText() const {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(2);
  os << "frames        " << frames << " (" << frames_used << " gave lengths)\n"
     << "scale         " << scale << " of the nominal set\n"
     << "segment    samples   median      sd     seen min..max   nominal before\n";
  for (const SegmentFit& s : segments) {
    os << "  " << s.from << "-" << s.to;
    for (size_t i = s.from.size() + s.to.size() + 1; i < 8; ++i) os << ' ';
    os << " " << s.samples << (s.learnt ? "" : " (too few: kept nominal)") << "   " << s.median_mm
       << "   " << s.sd_mm << "   " << s.min_seen_mm << ".." << s.max_seen_mm << "   "
       << s.nominal_before_mm << "\n";
  }
  return os.str();
}

MarkerSet CalibrateSubject(const std::vector<std::vector<Point3D>>& frames,
                           const MarkerSet& nominal, const SubjectCalibrationOptions& options,
                           SubjectCalibrationReport* report) {
  MarkerTracker tracker(nominal, options.tracker);
  const int k = nominal.size();
  const size_t ns = nominal.segments.size();
  std::vector<std::vector<double>> lengths(ns);
  std::vector<int> run(k, 0);
  LabelledFrame out;
  int64_t used = 0;
  for (size_t f = 0; f < frames.size(); ++f) {
    tracker.Update(static_cast<int64_t>(f), frames[f], &out);
    for (int l = 0; l < k; ++l)
      run[l] = out.markers[l].state == MarkerState::kMeasured ? run[l] + 1 : 0;
    bool any = false;
    for (size_t s = 0; s < ns; ++s) {
      const int a = nominal.segments[s].from, b = nominal.segments[s].to;
      if (run[a] < options.min_run_frames || run[b] < options.min_run_frames) continue;
      lengths[s].push_back((out.markers[a].position - out.markers[b].position).norm());
      any = true;
    }
    used += any;
  }
  // The hand's size: least squares of the medians against the nominal lengths.
  std::vector<double> median(ns, 0), sd(ns, 0), lo(ns, 0), hi(ns, 0);
  std::vector<char> learnt(ns, 0);
  double num = 0, den = 0;
  for (size_t s = 0; s < ns; ++s) {
    auto& v = lengths[s];
    if (static_cast<int>(v.size()) < options.min_samples) continue;
    std::sort(v.begin(), v.end());
    median[s] = v[v.size() / 2];
    std::vector<double> dev(v.size());
    for (size_t i = 0; i < v.size(); ++i) dev[i] = std::abs(v[i] - median[s]);
    std::nth_element(dev.begin(), dev.begin() + dev.size() / 2, dev.end());
    sd[s] = 1.4826 * dev[dev.size() / 2];
    lo[s] = v.front();
    hi[s] = v.back();
    learnt[s] = 1;
    num += median[s] * nominal.segments[s].nominal_mm;
    den += nominal.segments[s].nominal_mm * nominal.segments[s].nominal_mm;
  }
  if (den == 0)
    throw InputError(
        "subject calibration: the hand could not be labelled with confidence in any "
        "of the " +
        std::to_string(frames.size()) + " frames");
  const double scale = num / den;
  MarkerSet out_set = nominal;
  out_set.workspaces.clear();  // one person's, never another's
  out_set.scale_min = 1 - options.scale_tolerance;
  out_set.scale_max = 1 + options.scale_tolerance;
  out_set.has_subject = true;
  out_set.subject.name = options.subject_name;
  out_set.subject.frames = used;
  out_set.subject.scale = scale;
  if (report) {
    report->frames = static_cast<int64_t>(frames.size());
    report->frames_used = used;
    report->scale = scale;
    report->segments.clear();
  }
  for (size_t s = 0; s < ns; ++s) {
    const MarkerSet::Segment& before = nominal.segments[s];
    MarkerSet::Segment& g = out_set.segments[s];
    const double smin = before.min_mm * scale, smax = before.max_mm * scale;
    if (learnt[s]) {
      g.nominal_mm = median[s];
      g.sd_mm = std::max(sd[s], options.sd_floor_fraction * before.sd_mm * scale);
      g.min_mm = std::max(0.1, std::min(lo[s] - options.margin_mm, smin));
      g.max_mm = std::max(hi[s] + options.margin_mm, smax);
    } else {
      g.nominal_mm = before.nominal_mm * scale;
      g.sd_mm = before.sd_mm * scale;
      g.min_mm = smin;
      g.max_mm = smax;
    }
    if (report) {
      SubjectCalibrationReport::SegmentFit fit;
      fit.from = nominal.label(before.from);
      fit.to = nominal.label(before.to);
      fit.samples = static_cast<int64_t>(lengths[s].size());
      fit.learnt = learnt[s];
      fit.median_mm = learnt[s] ? median[s] : g.nominal_mm;
      fit.sd_mm = learnt[s] ? sd[s] : g.sd_mm;
      fit.min_seen_mm = learnt[s] ? lo[s] : 0;
      fit.max_seen_mm = learnt[s] ? hi[s] : 0;
      fit.nominal_before_mm = before.nominal_mm;
      report->segments.push_back(fit);
    }
  }
  std::string error;
  if (!out_set.IsValid(&error))
    throw InputError("subject calibration produced a bad set: " + error);
  return out_set;
}

}  // namespace yubi

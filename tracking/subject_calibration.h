#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tracking/labeler_options.h"
#include "tracking/marker_set.h"
#include "tracking/reconstruction.h"

namespace yubi {

// Subject calibration: learns one person's segment lengths from a short range-of-motion capture.
// The capture is labelled with the nominal set (its scale range lets a smaller or larger hand be
// found); a segment's length is sampled in frames where both its markers have been measured for
// `min_run_frames` frames in a row. The result is the nominal set with, per segment: nominal_mm
// the median length; sd_mm the robust spread, but at least sd_floor_fraction of the nominal set's
// sd scaled to this hand (a short capture shows less of the spread than a session will); and
// [min_mm, max_mm] the range seen widened by margin_mm, joined with the nominal range scaled to
// this hand (a short capture may miss the ends of the range of motion). Its scale range is
// narrowed to 1 ± scale_tolerance. Offline; any thread.
struct SubjectCalibrationOptions {
  MarkerTrackerOptions tracker;
  int min_run_frames = 10;
  int min_samples = 30;  // per segment; fewer keeps the scaled nominal values
  double margin_mm = 2.0;
  double sd_floor_fraction = 1.0;
  double scale_tolerance = 0.03;
  std::string subject_name;  // written into the set's subject section
};

struct SubjectCalibrationReport {
  int64_t frames = 0;       // frames in the capture
  int64_t frames_used = 0;  // frames that gave at least one length
  double scale = 1;         // the hand's size relative to the nominal set (least squares)
  struct SegmentFit {
    std::string from, to;
    int64_t samples = 0;
    bool learnt = false;  // enough samples; else the scaled nominal values were kept
    double median_mm = 0, sd_mm = 0, min_seen_mm = 0, max_seen_mm = 0;
    double nominal_before_mm = 0;
  };
  std::vector<SegmentFit> segments;
  std::string ToText() const;
};

// frames[i] are the reconstructed points of frame i of the capture (in order). Throws InputError
// when no segment could be learnt (the hand was never labelled with confidence).
MarkerSet CalibrateSubject(const std::vector<std::vector<Point3D>>& frames,
                           const MarkerSet& nominal, const SubjectCalibrationOptions& options = {},
                           SubjectCalibrationReport* report = nullptr);

}  // namespace yubi

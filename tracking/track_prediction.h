#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "tracking/labeler_options.h"
#include "tracking/labelling_frame.h"
#include "tracking/marker_graph.h"

namespace yubi {

// One label's track: where it was last measured, how it was moving, and how well it has been
// predicted.
struct MarkerTrack {
  bool alive = false;                             // measured at least once since the last reset
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();  // last measured, mm
  Eigen::Vector3d vel = Eigen::Vector3d::Zero();  // mm per frame
  int64_t last_frame = 0;
  int64_t found = 0;  // frame it was last found after a gap (or first)
  double err2 = 0;    // running mean of the squared prediction error, mm²
  // Where every label was when this one was last measured, for predicting it from them.
  std::vector<Eigen::Vector3d> snap;
  uint64_t snap_valid = 0;  // bit m: snap[m] was measured
};

// The gates around a label's prediction (mm), by how long it has been missing (`gap`, frames
// since it was last measured).
class TrackGates {
 public:
  explicit TrackGates(const MarkerTrackerOptions& options) : o_(options) {}
  // Around the constant-velocity prediction: gate.sigmas times the RMS prediction error, clamped
  // to [gate.min_mm, gate.max_mm], plus gate.growth_mm per frame missing beyond the first.
  double Track(const MarkerTrack& t, int64_t gap) const {
    return std::clamp(o_.gate.sigmas * std::sqrt(t.err2), o_.gate.min_mm, o_.gate.max_mm) +
           o_.gate.growth_mm * static_cast<double>(gap - 1);
  }
  // The squared prediction error a new track starts with (its gate at gate.max_mm).
  double InitialErr2() const {
    const double r = o_.gate.max_mm / o_.gate.sigmas;
    return r * r;
  }
  // Where a label missing for longer than coast_frames is first looked for, and named at once.
  double Accept(int64_t gap) const {
    return std::min(
        o_.reacquire.accept_radius_mm + o_.reacquire.accept_growth_mm * static_cast<double>(gap),
        o_.reacquire.accept_max_mm);
  }
  // The search's gate around the position predicted from the label's neighbours.
  double Reacquire(int64_t gap) const {
    return std::min(o_.reacquire.gate_mm + o_.reacquire.growth_mm * static_cast<double>(gap),
                    o_.reacquire.max_mm);
  }

 private:
  MarkerTrackerOptions o_;
};

// Where a label should be in the frame being labelled: at constant velocity up to coast_frames
// missing; then moved as its labelled neighbours moved since it was last seen (the frame of the
// segment next to it where one is known, else a weighted rigid fit of the labels measured then and
// now, nearer labels counting more); not at all after predict.neighbour_frames.
class TrackPredictor {
 public:
  TrackPredictor(const MarkerGraph& graph, const MarkerTrackerOptions& options)
      : g_(graph), o_(options) {}
  // False when the label cannot be predicted (never measured, or missing too long).
  bool Predict(const std::vector<MarkerTrack>& tracks, int l, const LabellingFrame& frame,
               Eigen::Vector3d* out) const;
  // The frame of a neighbour n1, n1's own neighbour n2 (the axis n2→n1) and a third label (the
  // plane, e.g. the finger's flexion plane), where they were when l was last seen and where they
  // are now. Only the joint between the label and n1 is not followed (a fingertip's last joint).
  bool PredictFromChain(const MarkerTrack& t, int l, const LabellingFrame& frame,
                        Eigen::Vector3d* out) const;

 private:
  const MarkerGraph& g_;
  MarkerTrackerOptions o_;
};

}  // namespace yubi

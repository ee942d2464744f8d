#include "tracking/labeler_options.h"

#include <string_view>

#include "util/check.h"

namespace yubi {
namespace {

using check::AtLeast;
using check::First;
using check::NonNegative;
using check::NotAbove;
using check::Positive;
using check::Range;

// "group.<problem>", or "" when there is none.
std::string In(const char* group, const std::string& problem) {
  return problem.empty() ? problem : std::string(group) + "." + problem;
}

}  // namespace

std::string TrackGateOptions::Check() const {
  return First({Positive("min_mm", min_mm), NotAbove("min_mm", min_mm, "max_mm", max_mm),
                Positive("sigmas", sigmas), NonNegative("growth_mm", growth_mm)});
}

std::string PredictionOptions::Check() const {
  return First({AtLeast("coast_frames", coast_frames, 1),
                NotAbove("coast_frames", coast_frames, "neighbour_frames", neighbour_frames)});
}

std::string ReacquireOptions::Check() const {
  return First({Positive("gate_mm", gate_mm), NotAbove("gate_mm", gate_mm, "max_mm", max_mm),
                NonNegative("growth_mm", growth_mm), NonNegative("immediate_mm", immediate_mm),
                NonNegative("accept_radius_mm", accept_radius_mm),
                NonNegative("accept_growth_mm", accept_growth_mm),
                NotAbove("accept_radius_mm", accept_radius_mm, "accept_max_mm", accept_max_mm)});
}

std::string GraphOptions::Check() const {
  return First({NonNegative("range_margin_mm", range_margin_mm),
                Range("angle_margin_deg", angle_margin_deg, 0, 90)});
}

std::string SegmentLengthOptions::Check() const {
  return First({Positive("tolerance_min_mm", tolerance_min_mm),
                NotAbove("tolerance_min_mm", tolerance_min_mm, "tolerance_mm", tolerance_mm),
                Positive("sigmas", sigmas), NonNegative("growth_mm", growth_mm),
                AtLeast("probation_frames", probation_frames, 0),
                NonNegative("swap_radius_mm", swap_radius_mm), NonNegative("close_mm", close_mm)});
}

std::string LabelSearchOptions::Check() const {
  return First({Positive("missing_cost", missing_cost),
                Positive("reacquire_missing_cost", reacquire_missing_cost),
                NonNegative("ambiguity_margin", ambiguity_margin),
                AtLeast("init_max_missing", init_max_missing, 0),
                AtLeast("init_min_labels", init_min_labels, 1), AtLeast("budget", budget, 1000)});
}

std::string RigidityOptions::Check() const {
  return First({Positive("follow_radius_mm", follow_radius_mm), Positive("drift_mm", drift_mm),
                Positive("z", z), Range("ratio", ratio, 1, 1e9), AtLeast("samples", samples, 1)});
}

std::string GapFillOptions::Check() const { return AtLeast("max_frames", max_frames, 0); }

std::string MarkerTrackerOptions::Check() const {
  return First({In("gate", gate.Check()), In("predict", predict.Check()),
                In("reacquire", reacquire.Check()), In("graph", graph.Check()),
                In("lengths", lengths.Check()), In("search", search.Check()),
                In("rigidity", rigidity.Check()), In("fill", fill.Check())});
}

}  // namespace yubi

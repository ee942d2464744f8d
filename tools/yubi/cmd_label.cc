// yubi markerset learn: a marker set learnt from a labelled capture of any marker layout.
// yubi label: a capture's points labelled offline with the labeller the live service runs.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "tools/yubi/commands.h"
#include "tracking/marker_files.h"
#include "tracking/marker_set.h"
#include "tracking/marker_set_learn.h"
#include "tracking/offline_labelling.h"
#include "util/error.h"
#include "util/yaml.h"

namespace yubi::tools {
namespace {

// "A-B" (the A-th to the B-th frame of the file, from 1) → frames [A-1, B); empty: all.
void SelectFrames(const std::string& range, const std::string& path,
                  std::vector<MarkerFrame>* frames) {
  if (range.empty()) return;
  long long a = 0, b = 0;
  char dash = 0, extra = 0;
  std::istringstream is(range);
  if (!(is >> a >> dash >> b) || dash != '-' || (is >> extra) || a < 1 || b < a)
    throw InputError("--frames: expected FIRST-LAST (from 1, FIRST <= LAST), got '" + range + "'");
  const long long n = static_cast<long long>(frames->size());
  if (a > n)
    throw InputError("--frames " + range + ": " + path + " has only " + std::to_string(n) +
                     " frames");
  frames->erase(frames->begin() + std::min(b, n), frames->end());
  frames->erase(frames->begin(), frames->begin() + (a - 1));
}

std::vector<std::string> SplitLabels(const std::string& list) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream is(list);
  while (std::getline(is, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

struct LearnArgs {
  std::string markers, out, labels, frames, name;
  double diameter = 5;
  double link_sd = 2.0, margin = 2, angle_margin = 10, scale_tolerance = 0.03;
};

void RunLearn(const LearnArgs& a) {
  MarkerRecording rec = ReadMarkerRecording(a.markers);
  SelectFrames(a.frames, a.markers, &rec.frames);
  const std::vector<std::string> in_file =
      rec.labels.empty() ? TrajectoryLabels(rec.frames) : rec.labels;
  std::vector<std::string> labels = a.labels.empty() ? in_file : SplitLabels(a.labels);
  for (const std::string& l : labels) {
    if (std::find(in_file.begin(), in_file.end(), l) != in_file.end()) continue;
    std::string have;
    for (const std::string& f : in_file) have += (have.empty() ? "" : ", ") + f;
    throw InputError(a.markers + ": --labels names '" + l + "', which the capture has no " +
                     "trajectory of (it has: " + (have.empty() ? "none, it is unlabelled" : have) +
                     ")");
  }
  MarkerSetLearnOptions o;
  o.name = a.name.empty() ? std::filesystem::path(a.out).stem().string() : a.name;
  o.marker_diameter_mm = a.diameter;
  o.link_sd_mm = a.link_sd;
  o.margin_mm = a.margin;
  o.angle_margin_deg = a.angle_margin;
  o.scale_tolerance = a.scale_tolerance;
  MarkerSetLearnReport report;
  MarkerSet set;
  try {
    set = LearnMarkerSet(rec.frames, labels, o, &report);
  } catch (const InputError& e) {
    throw InputError(a.markers + ": " + e.what());
  }
  set.Save(a.out);
  std::printf("%s", report.ToText().c_str());
  std::printf("wrote %s: %d markers, %zu chains, %zu segments, %zu angles\n", a.out.c_str(),
              set.size(), set.chains.size(), set.segments.size(), set.angles.size());
}

struct LabelArgs {
  std::string markers, marker_set, out, frames;
  bool fill_gaps = false;
  bool forward_only = false;
};

// A labelled capture must carry every label of the set it is compared with: a label it lacks is
// a set for other markers.
void CheckLabelsOfCapture(const MarkerRecording& rec, const MarkerSet& set, const LabelArgs& a) {
  const std::vector<std::string> in_file =
      rec.labels.empty() ? TrajectoryLabels(rec.frames) : rec.labels;
  auto has = [&](const std::string& l) {
    return std::find(in_file.begin(), in_file.end(), l) != in_file.end();
  };
  bool any = false;
  for (int m = 0; m < set.size(); ++m) any = any || has(set.label(m));
  if (!any) return;  // unlabelled, or labelled for other markers: nothing to compare with
  for (int m = 0; m < set.size(); ++m) {
    if (has(set.label(m))) continue;
    YamlNode::LoadFile(a.marker_set)["markers"][static_cast<size_t>(m)]["label"].Fail(
        "the capture " + a.markers + " is labelled but has no trajectory '" + set.label(m) +
        "': the set is for other markers (use a set learnt from this layout, or give the capture "
        "unlabelled)");
  }
}

void RunLabel(const LabelArgs& a) {
  const MarkerSet set = MarkerSet::Load(a.marker_set);
  MarkerRecording rec = ReadMarkerRecording(a.markers);
  SelectFrames(a.frames, a.markers, &rec.frames);
  CheckLabelsOfCapture(rec, set, a);
  OfflineLabellingOptions o;
  o.tracker.fill.enabled = a.fill_gaps;
  o.both_ways = !a.forward_only;
  OfflineLabellingReport report;
  MarkerRecording out;
  out.frames = LabelCapture(rec.frames, set, o, &report);
  out.frame_rate = rec.frame_rate;
  for (int m = 0; m < set.size(); ++m) out.labels.push_back(set.label(m));
  std::printf("%s", report.ToText().c_str());
  const MarkerWriteReport w = WriteMarkerRecording(a.out, out);
  std::printf("wrote %s: %lld frames", a.out.c_str(), static_cast<long long>(w.frames));
  if (w.points_left_out > 0)
    std::printf(", %lld unlabelled points left out", static_cast<long long>(w.points_left_out));
  std::printf("\n");
}

}  // namespace

void AddMarkersetCommand(CLI::App& app) {
  CLI::App* ms = app.add_subcommand("markerset", "Marker sets");
  ms->require_subcommand(1);
  auto args = std::make_shared<LearnArgs>();
  CLI::App* cmd = ms->add_subcommand(
      "learn",
      "Learn a marker set (docs/formats.md) from a labelled capture: the most constant distances "
      "(rigid clusters, segments along a finger), their ranges and spreads, the angles between "
      "them and the chains");
  cmd->add_option("--markers", args->markers, "Labelled marker file (.csv, .c3d, .trc, .tsv)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Marker set to write (YAML)")->required();
  cmd->add_option("--labels", args->labels,
                  "Comma-separated labels of the set, in order; default: every trajectory");
  cmd->add_option("--frames", args->frames,
                  "FIRST-LAST: learn on these frames of the file (from 1)");
  cmd->add_option("--name", args->name, "The set's name; default: the output file's stem");
  cmd->add_option("--marker-diameter", args->diameter, "Marker diameter (mm)")
      ->check(CLI::Range(0.1, 99.0));
  cmd->add_option("--link-sd", args->link_sd,
                  "Distances off the tree kept as links when their spread is at most this (mm)")
      ->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--margin", args->margin, "Widening of each length range (mm)")
      ->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--angle-margin", args->angle_margin, "Widening of each angle range (degrees)")
      ->check(CLI::Range(0.0, 90.0));
  cmd->add_option("--scale-tolerance", args->scale_tolerance,
                  "scale_range of the set: 1 ± this (another hand of this layout)")
      ->check(CLI::Range(0.0, 0.49));
  cmd->callback([args] { RunLearn(*args); });
}

void AddLabelCommand(CLI::App& app) {
  auto args = std::make_shared<LabelArgs>();
  CLI::App* cmd = app.add_subcommand(
      "label",
      "Label a capture's points with a marker set, by the live service's labeller (a labelled "
      "capture is relabelled, its labels ignored and compared with); reports what it could not "
      "label");
  cmd->add_option("--markers", args->markers, "Marker file (.csv, .c3d, .trc, .tsv)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--marker-set", args->marker_set, "Marker set (YAML)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Marker file to write (.csv, .c3d, .trc)")->required();
  cmd->add_option("--frames", args->frames, "FIRST-LAST: label these frames of the file (from 1)");
  cmd->add_flag("--forward-only", args->forward_only,
                "Label in frame order only, as the live service does (by default the capture is "
                "labelled backwards too, and the backward pass names what the forward one left)");
  cmd->add_flag("--fill-gaps", args->fill_gaps,
                "Write a hidden marker's predicted position for short gaps (flagged filled)");
  cmd->callback([args] { RunLabel(*args); });
}

}  // namespace yubi::tools

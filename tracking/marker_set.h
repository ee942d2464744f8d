#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "util/yaml.h"

namespace yubi {

// A marker set (docs/formats.md, `yubi.markerset/1`): the markers a subject wears, the chains they
// form along the body, and the marker-to-marker distances ("segments") that the labeller uses to
// tell them apart. Lengths are in mm, between marker centres.
//
// Chains are paths of markers (the two-finger set: index J1-J2-J3-J4-J6 and thumb J9-J8-J7-J5-J6,
// which share the wrist J6). Consecutive markers of a chain need a segment; the chains together
// must form a tree (no cycle), so that every chain is a simple path and no loop of joints exists.
// Segments between markers that are not neighbours on a chain are links: extra distances that stay
// nearly constant (across the palm, for example) and make labelling less ambiguous. Angles give the
// shape: the range of the angle between two segments that meet at a marker (180° is straight), so
// that a finger is never labelled bent backwards or folded onto itself.
//
// A set is either nominal (any adult of roughly this size: `scale_range` says how much a person's
// hand may be larger or smaller overall) or a subject's, learnt by CalibrateSubject
// (subject_calibration.h) from that person's range-of-motion capture.
//
// Plain data; FromYaml and Load validate, Check validates a set built in code.
class MarkerSet {
 public:
  struct Marker {
    std::string label;  // unique; J1…J9 for the paper's set
    std::string name;   // readable, e.g. "index tip"
  };
  struct Chain {
    std::string name;
    std::vector<int> markers;  // indices into `markers`, in order along the chain
  };
  struct Segment {
    int from = -1, to = -1;  // marker indices
    double nominal_mm = 0;   // the expected length: a typical value over the range of motion
    // The range the length takes over the whole range of motion (with a margin for marker
    // placement): the labeller never accepts a length outside it (times the hand's scale).
    double min_mm = 0, max_mm = 0;
    // How widely the length varies about nominal_mm: weights the length fit when labelling.
    // Written to files; when a file leaves it out it is (max_mm - min_mm) / 4.
    double sd_mm = 0;
  };
  struct Angle {
    int at = -1;         // the marker where the two segments meet
    int a = -1, b = -1;  // their other ends
    double min_deg = 0, max_deg = 180;
  };
  // Where a free end (a fingertip) can be, seen from the back of the hand: the positions it took
  // in a capture of the subject's range of motion, in the frame of three markers that keep their
  // shape (origin `frame[0]`, x axis towards `frame[1]`, xy plane through `frame[2]`; mm, at this
  // subject's size: a workspace is one person's and is not scaled). The labeller gives the label
  // only to a point within radius_mm of one of them while the frame's markers are labelled (one
  // it follows from frame to frame, within three times that), and judges the lengths from the end
  // to the frame's markers by the set's ranges alone: they change as fast as the finger flexes,
  // which the tracked lengths cannot follow. Learnt by LearnWorkspace (workspace.h).
  struct Workspace {
    int marker = -1;
    int frame[3] = {-1, -1, -1};
    double radius_mm = 8;
    std::vector<std::array<float, 3>> points;
  };
  struct SubjectInfo {   // set when the lengths were learnt from one person
    std::string name;    // free text, e.g. the subject's id
    int64_t frames = 0;  // frames of the capture that were used
    double scale = 1;    // overall size relative to the nominal set it was learnt from
  };

  std::string name;
  double marker_diameter_mm = 5;
  // Overall sizes (relative to the lengths below) the labeller tries when it first names the
  // markers.
  double scale_min = 1, scale_max = 1;
  std::vector<Marker> markers;
  std::vector<Chain> chains;
  std::vector<Segment> segments;
  std::vector<Angle> angles;
  std::vector<Workspace> workspaces;
  // For a set whose limbs carry markers only at their ends (a fingertip and the back of the hand):
  // a free end (the first or last marker of a chain that is on no other chain, such as a
  // fingertip) is the last point of its limb, so a point with other points on two opposite sides
  // within this distance (mm; more than 90° apart as seen from it) is in the middle of a limb —
  // the point of a marker the set does not have — and the labeller gives it the free end's label
  // only when nothing else fits. 0: off.
  double end_clearance_mm = 0;
  bool has_subject = false;
  SubjectInfo subject;

  // Reads the set from a file's root node; throws InputError naming file, line and key for: a wrong
  // format, an unknown key, a duplicate or malformed label, an unknown label in a chain or segment,
  // a chain that visits a marker twice or that closes a cycle with the other chains, a chain
  // neighbour pair without a segment, a segment given twice, min_mm > max_mm, a nominal outside
  // [min_mm, max_mm], non-positive lengths, a marker in no chain or segment, or an angle between
  // markers that are not joined by segments to its `at` marker, or outside [0, 180] degrees, or a
  // workspace of an unknown label, of a label given two, whose frame repeats a marker or contains
  // its own, or with no points.
  static MarkerSet FromYaml(const YamlNode& root);
  static MarkerSet Load(const std::string& path);
  // Writes the format FromYaml reads (lengths rounded to 0.01 mm); throws InputError when the file
  // cannot be written.
  void Save(const std::string& path) const;
  std::string ToYamlString() const;

  // The checks FromYaml makes, for a set built in code: false and a message naming the problem.
  bool IsValid(std::string* error) const;

  int size() const { return static_cast<int>(markers.size()); }
  // Index of the marker with this label, or -1.
  int Find(std::string_view label) const;
  // Index of the segment between markers a and b (either direction), or -1.
  int FindSegment(int a, int b) const;
  const std::string& label(int marker) const { return markers[marker].label; }
};

// Labels are printable and free of spaces, commas, semicolons and quotes (they go into CSV and C3D
// files), at most 32 characters (C3D's label width), and not "unlabeled".
bool IsValidMarkerLabel(std::string_view label);

// The labeller keeps per-label bit sets: a marker set has at most this many markers.
inline constexpr int kMaxMarkers = 64;

}  // namespace yubi

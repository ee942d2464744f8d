#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "tracking/marker_set.h"
#include "tracking/markers_csv.h"

namespace yubi {

// A marker set's workspaces (MarkerSet::Workspace): where each free end can be, seen from three
// markers of the back of the hand. Where the lengths from a fingertip to the hand only bound a
// shell around each hand marker, which a stray or the other fingertip crosses too, the workspace is
// the region the fingertip itself has been seen in. Plain data once built; any thread.
class Workspaces {
 public:
  Workspaces() = default;
  explicit Workspaces(const MarkerSet& set);

  bool empty() const { return of_.empty(); }
  // The workspace of marker m, or -1.
  int Of(int m) const { return m >= 0 && m < static_cast<int>(of_.size()) ? of_[m] : -1; }
  const MarkerSet::Workspace& get(int w) const { return ws_[w]; }
  int size() const { return static_cast<int>(ws_.size()); }

  // Whether a point at `end` is within workspace w, given its frame markers' positions (in the
  // order of Workspace::frame). False where the frame is degenerate (its three markers in a
  // line). A workspace is one person's, learnt at that hand's size: it is never scaled.
  // `extra_mm` widens its radius. Adds to *scanned the cells and points it looked at (the work).
  bool Inside(int w, const Eigen::Vector3d& end, const Eigen::Vector3d& origin,
              const Eigen::Vector3d& axis, const Eigen::Vector3d& plane, double extra_mm = 0,
              int64_t* scanned = nullptr) const;

  // Where `end` is in the frame (mm, divided by the scale); false where the frame is degenerate.
  static bool ToFrame(const Eigen::Vector3d& end, const Eigen::Vector3d& origin,
                      const Eigen::Vector3d& axis, const Eigen::Vector3d& plane, double scale,
                      Eigen::Vector3d* local);

 private:
  std::vector<MarkerSet::Workspace> ws_;
  // A workspace's points by cubes of its radius (at least 1 mm): a point within the radius of q is
  // in one of the cubes around q's.
  struct Grid {
    double cell = 1;
    Eigen::Vector3d lo, hi;                                  // bounding box of the points
    std::vector<std::array<float, 3>> points;                // sorted by cube
    std::unordered_map<int64_t, std::pair<int, int>> cells;  // cube → (first point, count)
  };
  std::vector<int> of_;  // [marker] → workspace, or -1
  std::vector<Grid> grids_;
};

// Learns the workspace of marker `end` from labelled frames: positions[f][m] is marker m's position
// in frame f (non-finite: not seen). Keeps one point per cube of `spacing_mm` the end visited, in
// the frame of `frame`; radius_mm is what the labeller allows around them. Throws InputError when
// fewer than min_frames frames have the end and the whole frame seen.
MarkerSet::Workspace LearnWorkspace(const std::vector<std::vector<Eigen::Vector3d>>& positions,
                                    int end, const int frame[3], double spacing_mm,
                                    double radius_mm, int min_frames = 100);

// `set` with a workspace for each of its free ends (a chain's end on no other chain: the
// fingertips), learnt from a labelled capture whose labels include the set's (a capture of the
// full set, for the reduced one). The frame is the three markers that are not free ends farthest
// from the nearest free end, in the set's order (the reduced set and the full set: J4, J5, J6).
// Replaces the set's workspaces. Throws InputError when the set has fewer than three such markers,
// or a free end is too rarely seen with them.
MarkerSet WithLearntWorkspaces(const MarkerSet& set, const std::vector<MarkerFrame>& capture,
                               double spacing_mm = 3.0, double radius_mm = 8.0);

}  // namespace yubi

#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "calibration/verdict.h"

namespace yubi {

// Ground-plane calibration: an L-frame lying on the floor sets the world frame (docs/formats.md: X
// horizontal, Y up, Z depth; mm). Its markers, reconstructed with a wand-calibrated rig, are
// identified from their known layout, and the rigid transform that carries them onto their known
// positions is applied to every camera. The scale stays the wand's.

// The L-frame's markers in the world it defines (default: the simulator's, sim/motion.h): the
// corner at the origin, markers along +X and one along +Z, all at Y = 0. At least three, not on one
// line, with distinct pairwise distances (so each marker can be recognised).
struct LFrameGeometry {
  std::vector<Eigen::Vector3d> markers = {{0, 0, 0}, {150, 0, 0}, {400, 0, 0}, {0, 0, 250}};
  std::string Check() const;  // names the problem, or ""
};

struct GroundOptions {
  LFrameGeometry lframe;
  // A candidate's pairwise distances must match within tolerance_mm + scale_tolerance × distance:
  // the relative part lets a rig of the wrong scale (a wrong wand length) still find the frame,
  // so that the report can say what is wrong.
  double match_tolerance_mm = 6;
  double match_scale_tolerance = 0.06;
  // Verdict thresholds: RMS distance of the averaged markers from the fitted frame (mm), and how
  // far the frame's measured size may differ from the configured one (relative) before the wand's
  // length is suspect.
  double good_rms_mm = 0.5, marginal_rms_mm = 2.0;
  double good_scale_error = 0.002, marginal_scale_error = 0.01;
  int min_frames = 1;  // frames in which the L-frame must be found
  std::string Check() const;
};

// Which point is which L-frame marker: result[k] is the index into `points` of marker k. Tries
// every assignment of distinct points whose pairwise distances d match the geometry's within
// tolerance_mm + scale_tolerance · d and returns the one with the smallest RMS distance error
// (*rms_mm) after removing a common scale.
std::optional<std::vector<int>> IdentifyLFrame(const std::vector<Eigen::Vector3d>& points,
                                               const LFrameGeometry& lframe, double tolerance_mm,
                                               double scale_tolerance = 0,
                                               double* rms_mm = nullptr);

// The rigid transform dst ≈ T · src minimising squared error (Umeyama, without scale), and the
// similarity scale a fit with scale would take (*scale; 1 = the same size).
Eigen::Isometry3d FitRigidTransform(const std::vector<Eigen::Vector3d>& src,
                                    const std::vector<Eigen::Vector3d>& dst,
                                    double* scale = nullptr);

// The rig expressed in a new world: every cam_from_world becomes cam_from_old · old_from_new.
Rig TransformRig(const Rig& rig, const Eigen::Isometry3d& new_from_old);

struct GroundResult {
  Verdict verdict = Verdict::kBad;
  std::vector<std::string> reasons;
  Rig rig;  // in the L-frame's world
  Eigen::Isometry3d new_from_old = Eigen::Isometry3d::Identity();
  int frames_found = 0;  // frames where the L-frame was identified
  int frames = 0;
  std::vector<Eigen::Vector3d> markers_old;  // averaged marker positions, input world
  double rms_mm = 0;                         // of the fitted markers
  double max_mm = 0;
  double scale = 1;  // measured size / configured size
  std::string ToText() const;
  void StoreQuality();  // into rig.quality
};

// Sets the world from reconstructed points: `frames[f]` holds frame f's points in the rig's world
// (the L-frame's markers among them, with strays possibly). Averages each identified marker over
// the frames (median per axis), then fits.
GroundResult SetGroundFromLFrame(const Rig& rig,
                                 const std::vector<std::vector<Eigen::Vector3d>>& frames,
                                 const GroundOptions& options);

}  // namespace yubi

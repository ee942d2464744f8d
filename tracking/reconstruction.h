#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "calibration/rig.h"
#include "capture/observation.h"

namespace yubi {

// A reconstructed 3-D point and the blobs that made it.
struct Point3D {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world, mm
  double residual_px = 0;                              // RMS reprojection error over its views
  double residual_mm = 0;    // RMS distance of the point from its views' rays
  uint32_t camera_mask = 0;  // bit c: camera c contributed
  struct View {
    int camera;
    int blob;  // index into that camera's observations
  };
  std::vector<View> views;
  int cameras() const { return static_cast<int>(views.size()); }
};

struct ReconstructionOptions {
  double epipolar_px = 1.5;  // a pair's blobs: distance from each other's epipolar line
  // A view belongs to a point when it reprojects within this. It assumes a good calibration (a wand
  // calibration reaches ~0.1 px); loosen it for a rig calibrated less well.
  double reproj_px = 0.6;
  double split_reproj_px = 2.0;  // the same for a half of a split merged blob (less precise)
  // A view is an outlier when its error exceeds both this and outlier_ratio × the RMS of the others
  // (two touching markers shift a blob's centroid by a fraction of a pixel).
  double outlier_min_px = 0.25;
  double outlier_ratio = 4.0;
  double two_view_epipolar_px = 0.5;  // RMS error limit for points seen by only two cameras
  // A point seen by only two cameras is hidden from the others by something, and the only things
  // there are the hand and its markers: it must lie this close to a point seen by three or more
  // cameras (when the frame has any). Unrelated blobs that happen to match make points elsewhere.
  double two_view_near_mm = 80;
  double min_angle_deg = 3;  // smallest angle between two rays that triangulates well
  // A clean blob this close to where an accepted point projects belongs to that point: it makes
  // no two-view point of its own behind it.
  double explained_px = 1.5;
  int refine_iterations = 4;  // Gauss-Newton steps on reprojection error
  // Points must lie in this box (world mm); a ghost from unrelated blobs usually does not.
  Eigen::Vector3d volume_min{-600, -100, -600};
  Eigen::Vector3d volume_max{600, 700, 600};
  bool allow_two_view = true;
  double split_weight = 0.05;  // weight of a half of a split merged blob against a clean view
  // Two markers' centres are at least a marker diameter apart: a point closer than this to a better
  // one is the same marker seen through other blobs, not a second marker.
  double min_separation_mm = 4.0;
  // A blob that stays put (within static_px) for static_frames frames in a row without being part
  // of a point seen by three or more cameras is a static reflection: it may not make a two-view
  // point. 0 turns this off. Needs the frames in order (Reconstruct keeps this state).
  int static_frames = 60;
  double static_px = 0.3;

  std::string Check() const;  // names the first bad field, or "" (util/check.h)
};

// Finds which blobs in different cameras are the same marker and triangulates them:
//   1. blobs are undistorted once;
//   2. every camera pair proposes points from blobs on each other's epipolar lines;
//   3. each proposal gathers the other cameras' blobs that reproject near it, is refined by
//      Gauss-Newton on the reprojection error, and loses any view whose error is out of bounds;
//   4. proposals are taken best first (more cameras, then lower error), each blob used at most
//      once; a proposal that lost blobs to a better one is re-evaluated with what is left.
// Reuses its buffers: one per reconstruction thread, not thread-safe.
class Reconstructor {
 public:
  Reconstructor(const Rig& rig, ReconstructionOptions options = {});

  // observations[c] are camera c's blobs (nullptr or empty: camera missing from the set).
  void Reconstruct(const std::vector<const std::vector<Observation>*>& observations,
                   std::vector<Point3D>* out);

  // Linear N-view triangulation (DLT in normalised coordinates) of undistorted views, then
  // Gauss-Newton refinement of the pixel reprojection error. Exposed for calibration and tests.
  Eigen::Vector3d Triangulate(const std::vector<Point3D::View>& views) const;

  const Rig& rig() const { return rig_; }

 private:
  struct Ray2D {
    Eigen::Vector2d xy;  // undistorted normalised coordinates
    Eigen::Vector2d uv;  // observed (distorted) pixel
    bool merged;         // the blob looks like two touching markers (and was not split)
    double weight;       // in triangulation: split halves of merged blobs count less
  };
  struct Candidate {
    std::vector<Point3D::View> views;
    Eigen::Vector3d X;
    double rms_px;
    double score;
  };
  bool Evaluate(Candidate* c, bool extend);
  Eigen::Vector3d Linear(const std::vector<Point3D::View>& views) const;
  void Refine(const std::vector<Point3D::View>& views, Eigen::Vector3d* X) const;
  double ReprojError(int cam, int blob, const Eigen::Vector3d& X) const;
  bool Free(int cam, int blob) const;
  bool ExplainedByAPoint(const std::vector<Point3D::View>& views, const Eigen::Vector3d& X,
                         const std::vector<Point3D>& points) const;

  Rig rig_;
  ReconstructionOptions o_;
  std::vector<Eigen::Matrix<double, 3, 4>> proj_;  // normalised projection [R | t]
  std::vector<Eigen::Matrix3d> essential_;         // [i * n + j]: x_j^T E x_i = 0
  std::vector<Eigen::Vector3d> centres_;
  std::vector<std::vector<Ray2D>> rays_;  // [camera][blob]
  std::vector<std::vector<uint8_t>> used_;
  std::vector<Candidate> candidates_;
  std::vector<std::vector<std::vector<int>>> in_;  // [camera][blob] → candidates holding it
  std::vector<int> heap_;
  // Per camera, blobs seen at the same place in earlier frames.
  struct StaticTrack {
    Eigen::Vector2d uv;
    int frames;
    bool in_point;  // was part of a point of >= 3 views
    bool seen;      // matched in the current frame
  };
  std::vector<std::vector<StaticTrack>> static_;
  std::vector<std::vector<int>> track_of_;  // [camera][blob] → index into static_[camera]
  void UpdateStatic();
  void MarkStaticUse(const std::vector<Point3D>& points);
  bool IsStatic(int cam, int blob) const;
};

}  // namespace yubi

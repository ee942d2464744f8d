#pragma once
// Helpers for the calibration tests and benchmarks (header only; not part of yubi_calibration):
// wand and L-frame observations from the synthetic world, and rig comparisons. Tests may use the
// higher layers (sim, tracking) as their source of known answers.

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "calibration/ground.h"
#include "calibration/rig.h"
#include "calibration/wand.h"
#include "sim/world.h"
#include "tracking/blob_detector.h"
#include "tracking/calibration_input.h"
#include "tracking/reconstruction.h"

namespace yubi::testing {

#ifdef YUBI_SOURCE_DIR
inline Rig ConfigRig(const std::string& name) {
  return Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/" + name);
}
#endif

// The rig with its poses forgotten: what a wand calibration starts from.
inline Rig IntrinsicsOnly(Rig rig) {
  for (PinholeCamera& c : rig.cameras) {
    c.rotation.setIdentity();
    c.translation.setZero();
  }
  rig.quality.clear();
  rig.camera_quality.clear();
  return rig;
}

// Wand samples from rendered images and blob detection (the real path), every `step`-th frame.
inline std::vector<WandSample> RenderedWandSamples(const Rig& truth, const SimOptions& sim,
                                                   int frames, int step, const WandGeometry& wand,
                                                   std::vector<WandFinderStats>* stats = nullptr) {
  const SyntheticWorld world(truth, sim, 120);
  const size_t n = truth.cameras.size();
  BlobDetector detector;
  std::vector<std::vector<uint8_t>> img(n);
  std::vector<std::vector<Observation>> obs(n);
  std::vector<const std::vector<Observation>*> ptrs(n);
  std::vector<WandFinderStats> local(n);
  std::vector<WandFinderStats>* st = stats ? stats : &local;
  st->resize(n);
  std::vector<WandSample> samples;
  for (int f = 0; f < frames; f += step) {
    const FrameTruth t = world.Truth(f);
    for (size_t c = 0; c < n; ++c) {
      const PinholeCamera& cam = truth.cameras[c];
      img[c].resize(static_cast<size_t>(cam.width) * cam.height);
      world.Render(static_cast<int>(c), t, img[c].data(), cam.width);
      detector.Detect(img[c].data(), cam.width, cam.height, cam.width, &obs[c]);
      ptrs[c] = t.dropped[c] ? nullptr : &obs[c];
    }
    WandSample s = FindWandInFrame(f, ptrs, truth, wand, WandFinderOptions(), st);
    if (s.views.size() >= 2) samples.push_back(std::move(s));
  }
  return samples;
}

// Wand samples from the true projections plus Gaussian noise (fast; for logic tests and benches).
// `keep(frame, camera)` may hide a camera's view.
template <typename Keep>
std::vector<WandSample> ProjectedWandSamples(const Rig& truth, const SimOptions& sim, int frames,
                                             int step, double noise_px, const WandGeometry& wand,
                                             Keep keep) {
  const SyntheticWorld world(truth, sim, 120);
  const size_t n = truth.cameras.size();
  std::mt19937_64 rng(sim.motion.seed + 99);
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<std::vector<Observation>> obs(n);
  std::vector<const std::vector<Observation>*> ptrs(n);
  std::vector<WandSample> samples;
  for (int f = 0; f < frames; f += step) {
    const FrameTruth t = world.Truth(f);
    for (size_t c = 0; c < n; ++c) {
      obs[c].clear();
      ptrs[c] = &obs[c];
      if (!keep(f, static_cast<int>(c))) continue;
      for (size_t m = 0; m < t.scene.markers.size(); ++m) {
        if (!t.views[c][m].visible) continue;
        Observation o;
        o.x = static_cast<float>(t.views[c][m].uv.x() + noise(rng));
        o.y = static_cast<float>(t.views[c][m].uv.y() + noise(rng));
        obs[c].push_back(o);
      }
    }
    WandSample s = FindWandInFrame(f, ptrs, truth, wand, WandFinderOptions(), nullptr);
    if (s.views.size() >= 2) samples.push_back(std::move(s));
  }
  return samples;
}

inline std::vector<WandSample> ProjectedWandSamples(const Rig& truth, const SimOptions& sim,
                                                    int frames, int step, double noise_px,
                                                    const WandGeometry& wand) {
  return ProjectedWandSamples(truth, sim, frames, step, noise_px, wand,
                              [](int, int) { return true; });
}

// The L-frame as the true rig's cameras see it (rendered, detected), reconstructed with `rig`.
inline std::vector<std::vector<Eigen::Vector3d>> RenderedLFramePoints(const Rig& truth,
                                                                      const Rig& rig, int frames,
                                                                      uint64_t seed = 3) {
  SimOptions sim;
  sim.motion.kind = MotionKind::kLFrame;
  sim.motion.seed = seed;
  const SyntheticWorld world(truth, sim, 120);
  const size_t n = truth.cameras.size();
  ReconstructionOptions ro;
  ro.volume_min = Eigen::Vector3d::Constant(-1e7);
  ro.volume_max = Eigen::Vector3d::Constant(1e7);
  ro.static_frames = 0;
  Reconstructor rec(rig, ro);
  BlobDetector detector;
  std::vector<std::vector<uint8_t>> img(n);
  std::vector<std::vector<Observation>> obs(n);
  std::vector<const std::vector<Observation>*> ptrs(n);
  std::vector<std::vector<Eigen::Vector3d>> out;
  std::vector<Point3D> points;
  for (int f = 0; f < frames; ++f) {
    const FrameTruth t = world.Truth(f);
    for (size_t c = 0; c < n; ++c) {
      const PinholeCamera& cam = truth.cameras[c];
      img[c].resize(static_cast<size_t>(cam.width) * cam.height);
      world.Render(static_cast<int>(c), t, img[c].data(), cam.width);
      detector.Detect(img[c].data(), cam.width, cam.height, cam.width, &obs[c]);
      ptrs[c] = &obs[c];
    }
    rec.Reconstruct(ptrs, &points);
    out.emplace_back();
    for (const Point3D& p : points) out.back().push_back(p.position);
  }
  return out;
}

// Per camera: centre error (mm) and rotation error (degrees) of `est` against `truth`, both in the
// same world.
struct RigError {
  std::vector<double> centre_mm, rotation_deg;
  double max_centre_mm = 0, max_rotation_deg = 0;
};
inline RigError CompareRigs(const Rig& est, const Rig& truth) {
  RigError e;
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    const PinholeCamera& a = est.cameras[c];
    const PinholeCamera& b = truth.cameras[c];
    e.centre_mm.push_back((a.Center() - b.Center()).norm());
    e.rotation_deg.push_back(Eigen::AngleAxisd(a.rotation * b.rotation.transpose()).angle() * 180 /
                             M_PI);
    e.max_centre_mm = std::max(e.max_centre_mm, e.centre_mm.back());
    e.max_rotation_deg = std::max(e.max_rotation_deg, e.rotation_deg.back());
  }
  return e;
}

// `est` carried into the true rig's world by the similarity (Umeyama with scale) that best maps its
// camera centres onto the true ones: a check independent of the ground step.
inline Rig AlignBySimilarity(const Rig& est, const Rig& truth, double* scale = nullptr) {
  const int n = static_cast<int>(truth.cameras.size());
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (int c = 0; c < n; ++c) {
    a.col(c) = est.cameras[c].Center();
    b.col(c) = truth.cameras[c].Center();
  }
  const Eigen::Matrix4d m = Eigen::umeyama(a, b, true);
  const double s = std::cbrt(m.topLeftCorner<3, 3>().determinant());
  if (scale) *scale = s;
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>() / s;
  const Eigen::Vector3d t = m.topRightCorner<3, 1>();
  Rig out = est;
  for (PinholeCamera& c : out.cameras) {
    // x_true = s R x_est + t  ⇒  x_cam = R_c x_est + t_c = R_c Rᵀ (x_true − t) / s + t_c; scale
    // the camera frame too so centres land where the similarity puts them.
    const Eigen::Vector3d centre = s * R * c.Center() + t;
    c.rotation = c.rotation * R.transpose();
    c.translation = -c.rotation * centre;
  }
  return out;
}

}  // namespace yubi::testing

#include "calibration/wand.h"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>
#include <ceres/rotation.h>
#include <ceres/sphere_manifold.h>

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <sstream>

#include "util/stats.h"

namespace yubi {
namespace {

// The window of image spacing ratios (middle marker's fraction along W1→W3) that a wand whose true
// fraction is f can show when one end is up to k_max times as far from the camera as the other:
// perspective maps f to f·k / ((1 − f) + f·k), k = depth(W3) / depth(W1).
void SpacingWindow(double f, double k_max, double* lo, double* hi) {
  auto image_fraction = [f](double k) { return f * k / ((1 - f) + f * k); };
  *lo = image_fraction(1.0 / k_max);
  *hi = image_fraction(k_max);
}

std::string Fmt(const char* format, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b, c);
  return buf;
}

// Two-view linear triangulation in normalised coordinates: camera 1 at [I | 0], camera 2 [R | t].
Eigen::Vector3d TriangulateTwo(const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                               const Eigen::Vector2d& x1, const Eigen::Vector2d& x2) {
  Eigen::Matrix<double, 3, 4> P1 = Eigen::Matrix<double, 3, 4>::Zero(), P2;
  P1.leftCols<3>().setIdentity();
  P2.leftCols<3>() = R;
  P2.col(3) = t;
  Eigen::Matrix4d A;
  A.row(0) = x1.x() * P1.row(2) - P1.row(0);
  A.row(1) = x1.y() * P1.row(2) - P1.row(1);
  A.row(2) = x2.x() * P2.row(2) - P2.row(0);
  A.row(3) = x2.y() * P2.row(2) - P2.row(1);
  const Eigen::Vector4d X =
      Eigen::JacobiSVD<Eigen::Matrix4d>(A, Eigen::ComputeFullV).matrixV().col(3);
  return X.head<3>() / X(3);
}

struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

// The wand's offsets along its direction from W1 (mm).
std::array<double, 3> Offsets(const WandGeometry& w) {
  return {0.0, w.positions_mm[1] - w.positions_mm[0], w.positions_mm[2] - w.positions_mm[0]};
}

// Projects one wand marker W1 + s·d through a camera pose (angle-axis, translation) and
// intrinsics; residual = predicted − observed pixel.
template <typename T>
void WandResidual(const T* pose, const T* intr, const T* dist, const T* wand, const double* s,
                  const double* uv, T* residuals) {
  for (int k = 0; k < 3; ++k) {
    const T p[3] = {wand[0] + s[k] * wand[3], wand[1] + s[k] * wand[4], wand[2] + s[k] * wand[5]};
    T pc[3];
    ceres::AngleAxisRotatePoint(pose, p, pc);
    pc[0] += pose[3];
    pc[1] += pose[4];
    pc[2] += pose[5];
    // Views behind a camera cannot occur near a solution; keep the residual finite (and flat)
    // rather than failing the evaluation.
    if (!(pc[2] > T(1e-3))) {
      residuals[2 * k] = T(1e3);
      residuals[2 * k + 1] = T(1e3);
      continue;
    }
    T px[2] = {T(0), T(0)};
    CameraModel::ImgFromCam(intr, dist, pc, px);
    residuals[2 * k] = px[0] - T(uv[2 * k]);
    residuals[2 * k + 1] = px[1] - T(uv[2 * k + 1]);
  }
}

// One camera's view of one wand sample, intrinsics held fixed (the common case: fewer Jet
// dimensions, so faster).
struct WandCostFixed {
  std::array<double, 4> intr;
  std::array<double, 5> dist;
  std::array<double, 3> s;
  std::array<double, 6> uv;
  template <typename T>
  bool operator()(const T* pose, const T* wand, T* residuals) const {
    T in[4], di[5];
    for (int i = 0; i < 4; ++i) in[i] = T(intr[i]);
    for (int i = 0; i < 5; ++i) di[i] = T(dist[i]);
    WandResidual(pose, in, di, wand, s.data(), uv.data(), residuals);
    return true;
  }
};

// The same with the camera's intrinsics and distortion as parameters.
struct WandCostIntrinsics {
  std::array<double, 3> s;
  std::array<double, 6> uv;
  template <typename T>
  bool operator()(const T* pose, const T* intr, const T* dist, const T* wand, T* residuals) const {
    WandResidual(pose, intr, dist, wand, s.data(), uv.data(), residuals);
    return true;
  }
};

using WandManifold = ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::SphereManifold<3>>;

// Fits W1 and the unit direction to three triangulated markers at known offsets.
bool FitWandLine(const std::array<Eigen::Vector3d, 3>& X, const std::array<double, 3>& s,
                 Eigen::Vector3d* p, Eigen::Vector3d* d) {
  // Least squares for X_k ≈ p + s_k v, then v normalised.
  const double ms = (s[0] + s[1] + s[2]) / 3;
  const Eigen::Vector3d mx = (X[0] + X[1] + X[2]) / 3;
  double ss = 0;
  Eigen::Vector3d sx = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    ss += (s[k] - ms) * (s[k] - ms);
    sx += (s[k] - ms) * (X[k] - mx);
  }
  const Eigen::Vector3d v = sx / ss;
  if (v.norm() < 1e-9) return false;
  *d = v.normalized();
  *p = mx - ms * *d;
  return true;
}

}  // namespace

std::string WandGeometry::Check() const {
  const auto& v = positions_mm;
  if (!(v[0] < v[1] && v[1] < v[2])) return "wand marker positions must increase";
  if (std::abs((v[1] - v[0]) - (v[2] - v[1])) < 10)
    return "wand spacing must be unequal (by at least 10 mm) so its ends can be told apart";
  return "";
}

std::string WandFinderOptions::Check() const {
  if (!(collinear_px > 0)) return "collinear_px must be positive";
  if (!(max_depth_ratio >= 1)) return "max_depth_ratio must be at least 1";
  if (!(min_length_px >= 0)) return "min_length_px must not be negative";
  return "";
}

void WandFinderStats::Merge(const WandFinderStats& o) {
  images += o.images;
  found += o.found;
  ambiguous += o.ambiguous;
  too_few_blobs += o.too_few_blobs;
  wrong_spacing += o.wrong_spacing;
  for (float r : o.wrong_ratios)
    if (wrong_ratios.size() < 2000) wrong_ratios.push_back(r);
}

std::optional<std::array<Eigen::Vector2d, 3>> FindWand(const std::vector<Eigen::Vector2d>& blobs,
                                                       const PinholeCamera& cam,
                                                       const WandGeometry& wand,
                                                       const WandFinderOptions& o,
                                                       WandFinderStats* stats) {
  WandFinderStats local;
  WandFinderStats& st = stats ? *stats : local;
  ++st.images;
  const size_t n = blobs.size();
  if (n < 3) {
    ++st.too_few_blobs;
    return std::nullopt;
  }
  if (n > 64) {  // a frame full of light: no way to tell the wand from the rest
    ++st.ambiguous;
    return std::nullopt;
  }
  // A straight bar images to a straight line only without distortion.
  std::vector<Eigen::Vector2d> und(n);
  for (size_t i = 0; i < n; ++i) und[i] = cam.UndistortPixel(blobs[i]);
  const double f = wand.middle_fraction();
  double lo, hi;
  SpacingWindow(f, o.max_depth_ratio, &lo, &hi);
  int found = 0, collinear = 0;
  std::array<int, 3> best{};
  float wrong_ratio = 0;
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = a + 1; b < n; ++b) {
      const Eigen::Vector2d ab = und[b] - und[a];
      const double len2 = ab.squaredNorm();
      if (len2 < o.min_length_px * o.min_length_px) continue;
      const double inv_len = 1.0 / std::sqrt(len2);
      for (size_t m = 0; m < n; ++m) {
        if (m == a || m == b) continue;
        const Eigen::Vector2d am = und[m] - und[a];
        const double t = am.dot(ab) / len2;
        if (t <= 0 || t >= 1) continue;
        const double off = std::abs(am.x() * ab.y() - am.y() * ab.x()) * inv_len;
        if (off > o.collinear_px) continue;
        ++collinear;
        if (t >= lo && t <= hi) {
          best = {static_cast<int>(a), static_cast<int>(m), static_cast<int>(b)};
          ++found;
        } else if (1 - t >= lo && 1 - t <= hi) {
          best = {static_cast<int>(b), static_cast<int>(m), static_cast<int>(a)};
          ++found;
        } else {
          wrong_ratio = static_cast<float>(std::min(t, 1 - t));
        }
      }
    }
  }
  if (found == 1) {
    ++st.found;
    return std::array<Eigen::Vector2d, 3>{blobs[best[0]], blobs[best[1]], blobs[best[2]]};
  }
  if (found > 1) {
    ++st.ambiguous;
  } else if (collinear > 0) {
    ++st.wrong_spacing;
    if (st.wrong_ratios.size() < 2000) st.wrong_ratios.push_back(wrong_ratio);
  }
  return std::nullopt;
}

std::string DiagnoseWandFinder(const std::string& camera, const WandFinderStats& st,
                               const WandGeometry& wand, const WandFinderOptions& o,
                               double min_found_fraction) {
  if (st.images == 0) return camera + ": no images";
  if (st.found >= min_found_fraction * st.images) return "";
  std::string s = camera + ": found the wand in " + std::to_string(st.found) + " of " +
                  std::to_string(st.images) + " images";
  const int64_t worst = std::max({st.too_few_blobs, st.wrong_spacing, st.ambiguous});
  if (worst == 0) return s;
  if (worst == st.wrong_spacing) {
    std::vector<float> r = st.wrong_ratios;
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    double lo, hi;
    SpacingWindow(wand.middle_fraction(), o.max_depth_ratio, &lo, &hi);
    const double f_lo = std::min(lo, 1 - hi), f_hi = std::min(hi, 1 - lo);
    s += Fmt("; %.0f images showed three blobs in a line with the middle one at %.2f of the way",
             static_cast<double>(st.wrong_spacing), r.empty() ? 0.0 : r[r.size() / 2]);
    s +=
        Fmt(" (the configured wand puts it at %.2f–%.2f): the wand's spacing does not match "
            "its configuration (positions ",
            f_lo, f_hi);
    s += Fmt("%g, %g, %g mm)", wand.positions_mm[0], wand.positions_mm[1], wand.positions_mm[2]);
  } else if (worst == st.too_few_blobs) {
    s += "; " + std::to_string(st.too_few_blobs) +
         " images had fewer than three blobs: the wand was out of view, or exposure or the "
         "blob threshold hides its markers";
  } else {
    s += "; " + std::to_string(st.ambiguous) +
         " images had more than one wand-like triple of blobs: stray reflections?";
  }
  return s;
}

std::string WandCalibrationOptions::Check() const {
  std::string p = wand.Check();
  if (!p.empty()) return p;
  if (min_samples < 10) return "min_samples must be at least 10";
  if (min_camera_samples < 5) return "min_camera_samples must be at least 5";
  if (min_pair_samples < 8) return "min_pair_samples must be at least 8";
  if (max_samples < min_samples) return "max_samples must be at least min_samples";
  if (!(huber_px > 0) || !(min_outlier_px > 0) || !(outlier_px >= min_outlier_px) ||
      !(outlier_sigmas > 0))
    return "huber_px, outlier_sigmas and min_outlier_px must be positive, outlier_px at least "
           "min_outlier_px";
  if (threads < 1) return "threads must be at least 1";
  if (max_passes < 1 || max_iterations < 1) return "max_passes and max_iterations must be positive";
  if (!(excellent_length_std_mm <= good_length_std_mm &&
        good_length_std_mm <= acceptable_length_std_mm))
    return "the wand length std limits must increase: excellent <= good <= acceptable";
  return "";
}

std::optional<Eigen::Vector3d> TriangulatePoint(const Rig& rig, const std::vector<int>& cameras,
                                                const std::vector<Eigen::Vector2d>& pixels) {
  const size_t n = cameras.size();
  if (n < 2) return std::nullopt;
  Eigen::MatrixXd A(2 * n, 4);
  for (size_t i = 0; i < n; ++i) {
    const PinholeCamera& c = rig.cameras[cameras[i]];
    const Eigen::Vector2d x = c.NormalizedFromPixel(pixels[i]);
    Eigen::Matrix<double, 3, 4> P;
    P.leftCols<3>() = c.rotation;
    P.col(3) = c.translation;
    A.row(2 * i) = x.x() * P.row(2) - P.row(0);
    A.row(2 * i + 1) = x.y() * P.row(2) - P.row(1);
  }
  const Eigen::Vector4d Xh =
      Eigen::JacobiSVD<Eigen::MatrixXd>(A, Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(Xh(3)) < 1e-12) return std::nullopt;
  Eigen::Vector3d X = Xh.head<3>() / Xh(3);
  // Gauss-Newton on the pixel error: the linear solution weighs views by depth.
  for (int iter = 0; iter < 3; ++iter) {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < n; ++i) {
      Eigen::Vector2d uv;
      Eigen::Matrix<double, 2, 3> J;
      if (!rig.cameras[cameras[i]].Project(X, &uv, &J)) return std::nullopt;
      const Eigen::Vector2d r = uv - pixels[i];
      JtJ += J.transpose() * J;
      Jtr += J.transpose() * r;
    }
    const Eigen::Vector3d step = JtJ.ldlt().solve(Jtr);
    if (!step.allFinite()) break;
    X -= step;
    if (step.norm() < 1e-9) break;
  }
  for (int c : cameras)
    if (rig.cameras[c].CamFromWorld(X).z() <= 0) return std::nullopt;
  return X;
}

bool InitializeWandRig(const Rig& intrinsics, const std::vector<WandSample>& samples,
                       const WandCalibrationOptions& o, Rig* out,
                       std::vector<std::string>* reasons) {
  const int n_cam = static_cast<int>(intrinsics.cameras.size());
  *out = intrinsics;
  std::vector<int> seen(n_cam, 0);
  std::vector<std::vector<int>> shared(n_cam, std::vector<int>(n_cam, 0));
  for (const WandSample& s : samples) {
    for (size_t i = 0; i < s.views.size(); ++i) {
      ++seen[s.views[i].camera];
      for (size_t j = i + 1; j < s.views.size(); ++j) {
        ++shared[s.views[i].camera][s.views[j].camera];
        ++shared[s.views[j].camera][s.views[i].camera];
      }
    }
  }
  bool ok = true;
  for (int c = 0; c < n_cam; ++c) {
    const std::string& name = intrinsics.cameras[c].name;
    if (seen[c] == 0) {
      reasons->push_back(name +
                         " never saw the wand at the same time as another camera: check "
                         "its view, focus, exposure and the blob threshold");
      ok = false;
    } else if (seen[c] < o.min_camera_samples) {
      reasons->push_back(name + " saw the wand in only " + std::to_string(seen[c]) +
                         " samples (need " + std::to_string(o.min_camera_samples) +
                         "): wave it longer where this camera looks");
      ok = false;
    }
  }
  if (!ok) return false;
  // The camera graph: which cameras can be linked by an essential matrix.
  std::vector<int> component(n_cam, -1);
  int n_comp = 0;
  for (int c = 0; c < n_cam; ++c) {
    if (component[c] >= 0) continue;
    std::vector<int> stack = {c};
    component[c] = n_comp;
    while (!stack.empty()) {
      const int a = stack.back();
      stack.pop_back();
      for (int b = 0; b < n_cam; ++b)
        if (component[b] < 0 && shared[a][b] >= o.min_pair_samples) {
          component[b] = n_comp;
          stack.push_back(b);
        }
    }
    ++n_comp;
  }
  if (n_comp > 1) {
    std::string groups;
    for (int k = 0; k < n_comp; ++k) {
      std::string g;
      for (int c = 0; c < n_cam; ++c)
        if (component[c] == k) g += (g.empty() ? "" : ", ") + intrinsics.cameras[c].name;
      groups += (groups.empty() ? "{" : " and {") + g + "}";
    }
    reasons->push_back("the camera graph is in " + std::to_string(n_comp) + " pieces: " + groups +
                       " share fewer than " + std::to_string(o.min_pair_samples) +
                       " wand samples; wave the wand where both groups see it");
    return false;
  }
  // Maximum spanning tree from camera 0 (Prim): each camera hangs on the one it shares most with.
  std::vector<int> parent(n_cam, -1), order = {0};
  std::vector<bool> in_tree(n_cam, false);
  in_tree[0] = true;
  while (static_cast<int>(order.size()) < n_cam) {
    int best_a = -1, best_b = -1, best_w = -1;
    for (int a : order)
      for (int b = 0; b < n_cam; ++b)
        if (!in_tree[b] && shared[a][b] > best_w) {
          best_w = shared[a][b];
          best_a = a;
          best_b = b;
        }
    parent[best_b] = best_a;
    in_tree[best_b] = true;
    order.push_back(best_b);
  }
  const std::array<double, 3> s = Offsets(o.wand);
  std::vector<Pose> cam_from_0(n_cam);
  for (size_t k = 1; k < order.size(); ++k) {
    const int c = order[k], p = parent[c];
    const PinholeCamera& cp = intrinsics.cameras[p];
    const PinholeCamera& cc = intrinsics.cameras[c];
    std::vector<cv::Point2d> xp, xc;
    std::vector<std::array<int, 2>> sample_of;  // (sample, marker)
    for (size_t si = 0; si < samples.size(); ++si) {
      const WandView *vp = nullptr, *vc = nullptr;
      for (const WandView& v : samples[si].views) {
        if (v.camera == p) vp = &v;
        if (v.camera == c) vc = &v;
      }
      if (!vp || !vc) continue;
      for (int m = 0; m < 3; ++m) {
        const Eigen::Vector2d a = cp.NormalizedFromPixel(vp->uv[m]);
        const Eigen::Vector2d b = cc.NormalizedFromPixel(vc->uv[m]);
        xp.emplace_back(a.x(), a.y());
        xc.emplace_back(b.x(), b.y());
        sample_of.push_back({static_cast<int>(si), m});
      }
    }
    const double focal = 0.25 * (cp.fx + cp.fy + cc.fx + cc.fy);
    cv::Mat mask;
    const cv::Mat E = cv::findEssentialMat(xp, xc, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, 0.999,
                                           2.0 / focal, mask);
    if (E.rows != 3 || E.cols != 3) {
      reasons->push_back("no essential matrix between " + cp.name + " and " + cc.name +
                         " (their shared wand views are degenerate)");
      return false;
    }
    cv::Mat R, t;
    const int good = cv::recoverPose(E, xp, xc, cv::Mat::eye(3, 3, CV_64F), R, t, mask);
    if (good < 8) {
      reasons->push_back("the relative pose of " + cc.name + " to " + cp.name +
                         " could not be recovered from their wand views");
      return false;
    }
    Pose rel;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) rel.R(i, j) = R.at<double>(i, j);
      rel.t(i) = t.at<double>(i);
    }
    // Scale: the wand's length in the pair's unit-baseline reconstruction.
    std::vector<double> lengths;
    for (size_t i = 0; i + 2 < sample_of.size(); i += 3) {
      if (!mask.at<uint8_t>(static_cast<int>(i)) || !mask.at<uint8_t>(static_cast<int>(i + 2)))
        continue;
      const Eigen::Vector3d X1 =
          TriangulateTwo(rel.R, rel.t, {xp[i].x, xp[i].y}, {xc[i].x, xc[i].y});
      const Eigen::Vector3d X3 =
          TriangulateTwo(rel.R, rel.t, {xp[i + 2].x, xp[i + 2].y}, {xc[i + 2].x, xc[i + 2].y});
      if (X1.z() > 0 && X3.z() > 0) lengths.push_back((X3 - X1).norm());
    }
    if (lengths.size() < 5) {
      reasons->push_back("the wand could not be measured between " + cp.name + " and " + cc.name);
      return false;
    }
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    rel.t *= (s[2] - s[0]) / lengths[lengths.size() / 2];
    cam_from_0[c].R = rel.R * cam_from_0[p].R;
    cam_from_0[c].t = rel.R * cam_from_0[p].t + rel.t;
  }
  for (int c = 0; c < n_cam; ++c) {
    out->cameras[c].rotation = cam_from_0[c].R;
    out->cameras[c].translation = cam_from_0[c].t;
  }
  return true;
}

WandBundleStats BundleAdjustWand(Rig* rig, const std::vector<WandSample>& samples,
                                 const WandCalibrationOptions& o,
                                 std::vector<std::vector<double>>* view_sq_px) {
  const auto t0 = std::chrono::steady_clock::now();
  WandBundleStats stats;
  const int n_cam = static_cast<int>(rig->cameras.size());
  const std::array<double, 3> s = Offsets(o.wand);
  std::vector<std::array<double, 6>> pose(n_cam);
  std::vector<std::array<double, 4>> intr(n_cam);
  std::vector<std::array<double, 5>> dist(n_cam);
  for (int c = 0; c < n_cam; ++c) {
    const PinholeCamera& cam = rig->cameras[c];
    const Eigen::Vector3d r = cam.RotationVector();
    pose[c] = {r.x(), r.y(), r.z(), cam.translation.x(), cam.translation.y(), cam.translation.z()};
    intr[c] = cam.intrinsics();
    dist[c] = cam.dist;
  }
  // Initial wand poses from the initial rig.
  std::vector<std::array<double, 6>> wand(samples.size());
  std::vector<uint8_t> usable(samples.size(), 0);
  for (size_t i = 0; i < samples.size(); ++i) {
    if (samples[i].views.size() < 2) continue;
    std::vector<int> cams;
    for (const WandView& v : samples[i].views) cams.push_back(v.camera);
    std::array<Eigen::Vector3d, 3> X;
    bool ok = true;
    for (int m = 0; m < 3 && ok; ++m) {
      std::vector<Eigen::Vector2d> px;
      for (const WandView& v : samples[i].views) px.push_back(v.uv[m]);
      const auto p = TriangulatePoint(*rig, cams, px);
      ok = p.has_value();
      if (ok) X[m] = *p;
    }
    Eigen::Vector3d p, d;
    if (!ok || !FitWandLine(X, s, &p, &d)) continue;
    wand[i] = {p.x(), p.y(), p.z(), d.x(), d.y(), d.z()};
    usable[i] = 1;
  }

  // Shared by all blocks and outliving every problem (declared first, destroyed last).
  WandManifold wand_manifold;
  ceres::HuberLoss loss(o.huber_px);
  // Refining intrinsics: fx, fy free, cx, cy held (a wand barely constrains the principal point);
  // k1, k2, k3 free, p1, p2 held.
  ceres::SubsetManifold intr_manifold(4, {2, 3});
  ceres::SubsetManifold dist_manifold(5, {2, 3});
  ceres::Problem::Options popt;
  popt.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  popt.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;

  ceres::Solver::Options sopt;
  // Few cameras, many wand samples: eliminate the wands (Schur) and solve the small dense camera
  // system.
  sopt.linear_solver_type = ceres::DENSE_SCHUR;
  sopt.num_threads = o.threads;
  sopt.max_num_iterations = o.max_iterations;
  sopt.function_tolerance = 1e-10;
  sopt.parameter_tolerance = 1e-10;
  sopt.minimizer_progress_to_stdout = o.verbose;
  sopt.logging_type = o.verbose ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;

  // Per view: in use, dropped as an outlier, or unused (its sample has under two views in use).
  constexpr uint8_t kOutlier = 1, kUnused = 2;
  std::vector<std::vector<uint8_t>> outlier(samples.size());
  for (size_t i = 0; i < samples.size(); ++i)
    outlier[i].assign(samples[i].views.size(), usable[i] ? 0 : kUnused);

  // One solve on the views still in use. The problem, its Schur ordering and its constant block
  // are made afresh from those views each time: removing blocks from a solved problem would leave
  // the ordering naming parameter blocks that are gone, which Ceres refuses to solve.
  auto solve = [&](ceres::Solver::Summary* summary) {
    ceres::Problem problem(popt);
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    std::vector<uint8_t> camera_used(n_cam, 0);
    for (size_t i = 0; i < samples.size(); ++i) {
      if (!usable[i]) continue;
      for (size_t j = 0; j < samples[i].views.size(); ++j) {
        if (outlier[i][j]) continue;
        const WandView& v = samples[i].views[j];
        std::array<double, 6> uv;
        for (int m = 0; m < 3; ++m) {
          uv[2 * m] = v.uv[m].x();
          uv[2 * m + 1] = v.uv[m].y();
        }
        const int c = v.camera;
        camera_used[c] = 1;
        if (o.refine_intrinsics) {
          auto* cost = new ceres::AutoDiffCostFunction<WandCostIntrinsics, 6, 6, 4, 5, 6>(
              new WandCostIntrinsics{s, uv});
          problem.AddResidualBlock(cost, &loss, pose[c].data(), intr[c].data(), dist[c].data(),
                                   wand[i].data());
        } else {
          auto* cost = new ceres::AutoDiffCostFunction<WandCostFixed, 6, 6, 6>(
              new WandCostFixed{intr[c], dist[c], s, uv});
          problem.AddResidualBlock(cost, &loss, pose[c].data(), wand[i].data());
        }
      }
      problem.SetManifold(wand[i].data(), &wand_manifold);
      ordering->AddElementToGroup(wand[i].data(), 0);
    }
    // The gauge: camera 0 (or, should it have lost every view, the first camera left).
    bool gauge = false;
    for (int c = 0; c < n_cam; ++c) {
      if (!camera_used[c]) continue;
      ordering->AddElementToGroup(pose[c].data(), 1);
      if (!gauge) problem.SetParameterBlockConstant(pose[c].data());
      gauge = true;
      if (o.refine_intrinsics) {
        problem.SetManifold(intr[c].data(), &intr_manifold);
        problem.SetManifold(dist[c].data(), &dist_manifold);
        ordering->AddElementToGroup(intr[c].data(), 1);
        ordering->AddElementToGroup(dist[c].data(), 1);
      }
    }
    ceres::Solver::Options pass_options = sopt;
    pass_options.linear_solver_ordering = ordering;
    ceres::Solve(pass_options, &problem, summary);
    if (o.verbose) std::fprintf(stderr, "%s\n", summary->FullReport().c_str());
  };
  auto view_error = [&](size_t i, size_t j, double* sq) {
    const WandView& v = samples[i].views[j];
    const int c = v.camera;
    double res[6];
    WandResidual(pose[c].data(), intr[c].data(), dist[c].data(), wand[i].data(), s.data(),
                 std::array<double, 6>{v.uv[0].x(), v.uv[0].y(), v.uv[1].x(), v.uv[1].y(),
                                       v.uv[2].x(), v.uv[2].y()}
                     .data(),
                 res);
    double worst = 0;
    *sq = 0;
    for (int m = 0; m < 3; ++m) {
      const double e2 = res[2 * m] * res[2 * m] + res[2 * m + 1] * res[2 * m + 1];
      *sq += e2;
      worst = std::max(worst, e2);
    }
    return std::sqrt(worst);
  };

  ceres::Solver::Summary summary;
  for (int pass = 0; pass < o.max_passes; ++pass) {
    if (std::none_of(usable.begin(), usable.end(), [](uint8_t u) { return u != 0; })) {
      stats.failed = true;
      stats.message = "no wand sample is left with two views to solve for";
      break;
    }
    // A failed solve may leave its parameters anywhere: keep what the last good one found.
    const auto pose0 = pose;
    const auto intr0 = intr;
    const auto dist0 = dist;
    const auto wand0 = wand;
    solve(&summary);
    ++stats.passes;
    const int iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
    stats.iterations += iterations;
    stats.message = summary.message;
    char line[160];
    if (summary.termination_type == ceres::FAILURE || !summary.IsSolutionUsable()) {
      pose = pose0;
      intr = intr0;
      dist = dist0;
      wand = wand0;
      stats.failed = true;
      std::snprintf(line, sizeof line, "pass %d: Ceres ended with %s: ", pass + 1,
                    ceres::TerminationTypeToString(summary.termination_type));
      stats.summary += line + summary.message + "\n";
      break;
    }
    std::snprintf(line, sizeof line, "pass %d: %d iterations, cost %.6g -> %.6g, %s: ", pass + 1,
                  iterations, summary.initial_cost, summary.final_cost,
                  ceres::TerminationTypeToString(summary.termination_type));
    stats.summary += line + summary.message + "\n";
    stats.converged = summary.termination_type == ceres::CONVERGENCE;
    // How fast the cost was still falling at the end (largest relative decrease of the last few
    // steps): tells a solve cut short by the iteration limit that had settled from one that had
    // not.
    stats.last_relative_decrease = 0;
    int steps = 0;
    for (auto it = summary.iterations.rbegin(); it != summary.iterations.rend() && steps < 5;
         ++it) {
      if (it->iteration == 0 || !it->step_is_successful) continue;
      stats.last_relative_decrease =
          std::max(stats.last_relative_decrease,
                   it->cost_change / std::max(it->cost + it->cost_change, 1e-300));
      ++steps;
    }
    if (pass + 1 == o.max_passes) break;
    // Drop views that do not fit (a stray blob taken for a marker, two markers merged) and solve
    // again without them. The limit follows the blob noise the fit shows: a marker error's length
    // is Rayleigh distributed, and the median of a view's worst of three is 1.777 σ.
    std::vector<double> errors;
    for (size_t i = 0; i < samples.size(); ++i)
      for (size_t j = 0; j < samples[i].views.size(); ++j) {
        double sq;
        if (!outlier[i][j]) errors.push_back(view_error(i, j, &sq));
      }
    const double sigma = Median(errors) / 1.777;
    const double limit = std::clamp(o.outlier_sigmas * sigma, o.min_outlier_px, o.outlier_px);
    stats.outlier_limit_px = limit;
    int dropped = 0;
    for (size_t i = 0; i < samples.size(); ++i) {
      if (!usable[i]) continue;
      int left = 0;
      for (size_t j = 0; j < samples[i].views.size(); ++j) {
        double sq;
        if (!outlier[i][j] && view_error(i, j, &sq) > limit) {
          outlier[i][j] = kOutlier;
          ++dropped;
        }
        left += outlier[i][j] ? 0 : 1;
      }
      // One view cannot place a wand; it would only pull on its camera.
      if (left < 2) {
        for (size_t j = 0; j < samples[i].views.size(); ++j)
          if (!outlier[i][j]) outlier[i][j] = kUnused;
        usable[i] = 0;
      }
    }
    if (dropped == 0) break;
  }
  if (!stats.summary.empty()) stats.summary.pop_back();
  double sq_sum = 0;
  std::vector<std::vector<double>> view_sq(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    view_sq[i].assign(samples[i].views.size(), -1.0);
    for (size_t j = 0; j < samples[i].views.size(); ++j) {
      if (outlier[i][j]) {
        if (outlier[i][j] == kOutlier) ++stats.outliers;
        if (outlier[i][j] == kUnused) {
          view_sq[i][j] = -2;
          ++stats.unused;
        }
        continue;
      }
      view_error(i, j, &view_sq[i][j]);
      sq_sum += view_sq[i][j];
      stats.observations += 3;
    }
  }
  stats.rms_px = stats.observations ? std::sqrt(sq_sum / stats.observations) : 0;
  for (int c = 0; c < n_cam; ++c) {
    PinholeCamera& cam = rig->cameras[c];
    cam.SetRotationVector(Eigen::Vector3d(pose[c][0], pose[c][1], pose[c][2]));
    cam.translation = Eigen::Vector3d(pose[c][3], pose[c][4], pose[c][5]);
    if (o.refine_intrinsics) {
      cam.fx = intr[c][0];
      cam.fy = intr[c][1];
      cam.dist = dist[c];
    }
  }
  if (view_sq_px != nullptr) *view_sq_px = std::move(view_sq);
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return stats;
}

WandCalibrationResult CalibrateWand(const Rig& initial, const std::vector<WandSample>& all,
                                    const WandCalibrationOptions& o) {
  WandCalibrationResult r;
  r.rig = initial;
  VerdictBuilder verdict;
  const std::string problem = o.Check();
  if (!problem.empty()) {
    verdict.Add(Verdict::kBad, "options: " + problem);
    r.reasons = verdict.reasons;
    return r;
  }
  const int n_cam = static_cast<int>(initial.cameras.size());
  // Samples seen by two or more cameras, thinned evenly to at most max_samples.
  std::vector<WandSample> samples;
  for (const WandSample& s : all) {
    bool valid = s.views.size() >= 2;
    for (const WandView& v : s.views) valid = valid && v.camera >= 0 && v.camera < n_cam;
    if (valid) samples.push_back(s);
  }
  if (static_cast<int>(samples.size()) > o.max_samples) {
    std::vector<WandSample> thin;
    const double step = static_cast<double>(samples.size()) / o.max_samples;
    for (int k = 0; k < o.max_samples; ++k) thin.push_back(samples[static_cast<size_t>(k * step)]);
    samples = std::move(thin);
  }
  r.cameras.resize(n_cam);
  for (int c = 0; c < n_cam; ++c) r.cameras[c].name = initial.cameras[c].name;
  if (samples.empty()) {
    verdict.Add(Verdict::kBad, "the wand was never found by two cameras at once");
  } else if (static_cast<int>(samples.size()) < o.min_samples) {
    verdict.Add(Verdict::kBad, "only " + std::to_string(samples.size()) +
                                   " wand samples seen by two or more cameras (need " +
                                   std::to_string(o.min_samples) + "): wave the wand longer");
  }
  std::vector<std::string> init_reasons;
  Rig rig;
  if (!InitializeWandRig(initial, samples, o, &rig, &init_reasons)) {
    for (auto& reason : init_reasons) verdict.Add(Verdict::kBad, reason);
  }
  if (verdict.verdict == Verdict::kBad) {
    r.verdict = verdict.verdict;
    r.reasons = verdict.reasons;
    for (const WandSample& s : samples)
      for (const WandView& v : s.views) ++r.cameras[v.camera].samples;
    return r;
  }
  // A wand whose middle marker is elsewhere than configured cannot fit its hard constraint: every
  // view would look like an outlier. Catch it from the initial poses, which do not depend on where
  // the middle marker is.
  {
    std::vector<double> middle;
    const std::array<double, 3> off = Offsets(o.wand);
    const size_t step = std::max<size_t>(1, samples.size() / 500);
    for (size_t i = 0; i < samples.size(); i += step) {
      std::vector<int> cams;
      std::array<std::vector<Eigen::Vector2d>, 3> px;
      for (const WandView& v : samples[i].views) {
        cams.push_back(v.camera);
        for (int m = 0; m < 3; ++m) px[m].push_back(v.uv[m]);
      }
      const auto a = TriangulatePoint(rig, cams, px[0]);
      const auto b = TriangulatePoint(rig, cams, px[1]);
      const auto c = TriangulatePoint(rig, cams, px[2]);
      if (!a || !b || !c) continue;
      const Eigen::Vector3d axis = (*c - *a).normalized();
      // Scaled to the configured length, as the initial poses were.
      middle.push_back((*b - *a).dot(axis) * off[2] / (*c - *a).norm() - off[1]);
    }
    if (!middle.empty()) {
      std::nth_element(middle.begin(), middle.begin() + middle.size() / 2, middle.end());
      r.middle_error_mean_mm = middle[middle.size() / 2];
    }
    if (std::abs(r.middle_error_mean_mm) > 2 * o.max_middle_error_mm) {
      verdict.Add(Verdict::kBad,
                  Fmt("the middle marker sits %.1f mm from where the configured wand puts it "
                      "(%.0f mm from W1): the wand's spacing does not match its configuration",
                      r.middle_error_mean_mm, off[1]));
      r.verdict = verdict.verdict;
      r.reasons = verdict.reasons;
      return r;
    }
  }
  std::vector<std::vector<double>> view_sq;
  const WandBundleStats bs = BundleAdjustWand(&rig, samples, o, &view_sq);
  r.rig = rig;
  r.rms_px = bs.rms_px;
  r.iterations = bs.iterations;
  r.solve_seconds = bs.seconds;
  r.solver_summary = bs.summary;
  r.converged = bs.converged;
  if (bs.failed) {
    verdict.Add(Verdict::kBad, "the bundle adjustment failed: " + bs.message);
    r.verdict = verdict.verdict;
    r.reasons = verdict.reasons;
    return r;
  }

  // Per camera figures, and the wand measured without its geometry: each marker triangulated on
  // its own from the views the bundle kept.
  constexpr int kGrid = 8;
  std::vector<std::vector<uint8_t>> cells(n_cam, std::vector<uint8_t>(kGrid * kGrid, 0));
  std::vector<double> sq(n_cam, 0);
  std::vector<double> length_err, middle_err;
  std::vector<std::vector<double>> camera_length_err(n_cam), camera_noise(n_cam);
  const std::array<double, 3> off = Offsets(o.wand);
  int64_t views_used = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    std::vector<int> cams;
    std::array<std::vector<Eigen::Vector2d>, 3> px;
    for (size_t j = 0; j < samples[i].views.size(); ++j) {
      const WandView& v = samples[i].views[j];
      if (view_sq[i][j] < 0) {
        if (view_sq[i][j] == -1) ++r.cameras[v.camera].outliers;
        continue;
      }
      CameraWandQuality& q = r.cameras[v.camera];
      ++q.samples;
      sq[v.camera] += view_sq[i][j];
      cams.push_back(v.camera);
      const PinholeCamera& cam = rig.cameras[v.camera];
      for (int m = 0; m < 3; ++m) {
        px[m].push_back(v.uv[m]);
        const int gx = std::clamp(static_cast<int>(v.uv[m].x() * kGrid / cam.width), 0, kGrid - 1);
        const int gy = std::clamp(static_cast<int>(v.uv[m].y() * kGrid / cam.height), 0, kGrid - 1);
        cells[v.camera][gy * kGrid + gx] = 1;
      }
      // A straight bar images to a straight line whatever the poses: the middle marker's distance
      // from the line through the outer two is blob noise (and uncorrected distortion) alone. Its
      // variance is σ²·(1 + t² + (1 − t)²) for the middle marker at t along the line.
      const Eigen::Vector2d a = cam.UndistortPixel(v.uv[0]), b = cam.UndistortPixel(v.uv[2]);
      const Eigen::Vector2d am = cam.UndistortPixel(v.uv[1]) - a, ab = b - a;
      const double len2 = ab.squaredNorm();
      if (len2 > 1) {
        const double t = am.dot(ab) / len2;
        const double d = (am.x() * ab.y() - am.y() * ab.x()) / std::sqrt(len2);
        camera_noise[v.camera].push_back(std::abs(d) / std::sqrt(1 + t * t + (1 - t) * (1 - t)));
      }
    }
    if (cams.size() < 2) continue;
    ++r.samples_used;
    views_used += static_cast<int64_t>(cams.size());
    std::array<Eigen::Vector3d, 3> X;
    bool ok = true;
    for (int m = 0; m < 3 && ok; ++m) {
      const auto p = TriangulatePoint(rig, cams, px[m]);
      ok = p.has_value();
      if (ok) X[m] = *p;
    }
    if (!ok) continue;
    const Eigen::Vector3d axis = X[2] - X[0];
    length_err.push_back(axis.norm() - off[2]);
    middle_err.push_back((X[1] - X[0]).dot(axis.normalized()) - off[1]);
    for (int c : cams) camera_length_err[c].push_back(length_err.back());
  }
  // Reprojection RMS (per marker, 2-D) that blob noise of σ per axis leaves after the fit: each
  // sample's wand takes 5 of its 6·views residuals.
  const double views_per_sample =
      r.samples_used ? static_cast<double>(views_used) / r.samples_used : 2.0;
  const double noise_to_rms = std::sqrt(2 * std::max(0.0, 1 - 5 / (6 * views_per_sample)));
  std::vector<double> noises;
  for (int c = 0; c < n_cam; ++c) {
    CameraWandQuality& q = r.cameras[c];
    q.rms_px = q.samples ? std::sqrt(sq[c] / (3.0 * q.samples)) : 0;
    q.length_error_mean_mm = Mean(camera_length_err[c]);
    q.length_error_std_mm = Std(camera_length_err[c]);
    q.coverage =
        static_cast<double>(std::count(cells[c].begin(), cells[c].end(), 1)) / cells[c].size();
    q.blob_noise_px = 1.4826 * Median(camera_noise[c]);  // robust: a few bad views do not count
    q.expected_rms_px = noise_to_rms * q.blob_noise_px;
    if (!camera_noise[c].empty()) noises.push_back(q.blob_noise_px);
  }
  r.blob_noise_px = Median(noises);
  r.expected_rms_px = noise_to_rms * r.blob_noise_px;
  r.length_error_mean_mm = Mean(length_err);
  r.length_error_std_mm = Std(length_err);
  r.middle_error_mean_mm = Mean(middle_err);
  r.point_error_mm = std::sqrt(1.5) * r.length_error_std_mm;

  // Verdict. Bad only for what cannot be used; the rest says what it means for tracking.
  for (int c = 0; c < n_cam; ++c) {
    const CameraWandQuality& q = r.cameras[c];
    if (q.samples < o.min_camera_samples)
      verdict.Add(Verdict::kBad, q.name + " kept only " + std::to_string(q.samples) +
                                     " wand samples after outlier rejection (need " +
                                     std::to_string(o.min_camera_samples) +
                                     "): it cannot be placed; wave the wand where it looks");
  }
  if (std::abs(r.middle_error_mean_mm) > o.max_middle_error_mm) {
    verdict.Add(Verdict::kBad,
                Fmt("the middle marker sits %.1f mm from where the configured wand puts it "
                    "(%.0f mm from W1): the wand's spacing does not match its configuration",
                    r.middle_error_mean_mm, off[1]));
  }
  if (!bs.converged) {
    // Stopped by the iteration limit: usable only if the cost had stopped falling.
    const bool settled = bs.last_relative_decrease < 1e-6;
    verdict.Add(settled ? Verdict::kMarginal : Verdict::kBad,
                Fmt("the bundle adjustment stopped at its iteration limit (%.0f) with the cost "
                    "still falling by %.1e of itself per iteration",
                    o.max_iterations, bs.last_relative_decrease) +
                    (settled ? " (settled enough to use)" : ": not converged") + "; " + bs.message);
  }
  const double std_mm = r.length_error_std_mm;
  r.rating = std_mm <= o.excellent_length_std_mm    ? "excellent"
             : std_mm <= o.good_length_std_mm       ? "good"
             : std_mm <= o.acceptable_length_std_mm ? "acceptable"
                                                    : "poor";
  if (std_mm > o.acceptable_length_std_mm) {
    verdict.Add(Verdict::kMarginal,
                Fmt("the wand's length varies by %.2f mm (std) over the volume (acceptable up to "
                    "%.1f mm): expect 3-D points off by about %.1f mm",
                    std_mm, o.acceptable_length_std_mm, r.point_error_mm));
  }
  if (std::abs(r.length_error_mean_mm) > o.max_length_bias_mm) {
    verdict.Add(Verdict::kMarginal,
                Fmt("the wand measures %+.2f mm against its configured length on average: "
                    "distances in the volume are off by %.2f %%; check the focal lengths and the "
                    "wand's positions",
                    r.length_error_mean_mm, 100 * r.length_error_mean_mm / off[2]));
  }
  auto check_rms = [&](const std::string& who, double rms, double noise, double expected) {
    if (rms <= o.max_reprojection_px || rms <= o.max_noise_ratio * expected) return;
    verdict.Add(Verdict::kMarginal,
                who + Fmt("reprojection RMS %.2f px is %.1f× what the blob noise (%.2f px) "
                          "explains: unsynchronised cameras, wrong intrinsics or distortion",
                          rms, expected > 0 ? rms / expected : 0.0, noise));
  };
  check_rms("", r.rms_px, r.blob_noise_px, r.expected_rms_px);
  for (int c = 0; c < n_cam; ++c) {
    const CameraWandQuality& q = r.cameras[c];
    if (q.samples < o.min_camera_samples) continue;
    check_rms(q.name + ": ", q.rms_px, q.blob_noise_px, q.expected_rms_px);
    // The outlier limit follows the rig's noise, so one camera that fits worse than the rest
    // loses its views instead of raising its RMS.
    const double dropped = static_cast<double>(q.outliers) / (q.outliers + q.samples);
    if (dropped > o.max_outlier_fraction)
      verdict.Add(
          Verdict::kMarginal,
          q.name + Fmt(": %.0f %% of its wand views did not fit the others (beyond %.2f px):"
                       " wrong intrinsics, a camera out of sync or stray reflections",
                       100 * dropped, bs.outlier_limit_px));
    const double coverage = o.refine_intrinsics ? o.good_coverage_refine : o.good_coverage;
    if (q.coverage < coverage)
      verdict.Add(Verdict::kMarginal,
                  q.name + Fmt(": the wand visited only %.0f %% of the image", 100 * q.coverage) +
                      (o.refine_intrinsics ? " (too little to refine its distortion)"
                                           : ": points elsewhere in its view are extrapolated"));
  }
  r.verdict = verdict.verdict;
  r.reasons = verdict.reasons;
  r.StoreQuality();
  return r;
}

std::string WandCalibrationResult::ToText() const {
  std::string s;
  char buf[512];
  if (samples_used > 0)
    s += "camera      samples  outliers  rms_px  noise_px  length_error_mm (mean ± std)  "
         "coverage\n";
  for (const CameraWandQuality& q : cameras) {
    if (samples_used == 0) break;
    std::snprintf(buf, sizeof buf,
                  "%-10s  %7d  %8d  %6.3f  %8.3f  %+9.4f ± %7.4f            %5.0f %%\n",
                  q.name.c_str(), q.samples, q.outliers, q.rms_px, q.blob_noise_px,
                  q.length_error_mean_mm, q.length_error_std_mm, 100 * q.coverage);
    s += buf;
  }
  if (samples_used > 0) {
    std::snprintf(buf, sizeof buf,
                  "overall: %d samples, reprojection RMS %.3f px (blob noise %.3f px explains "
                  "%.3f px), wand length error %+.3f ± %.3f mm (mean ± std), middle marker "
                  "%+.3f mm\n",
                  samples_used, rms_px, blob_noise_px, expected_rms_px, length_error_mean_mm,
                  length_error_std_mm, middle_error_mean_mm);
    s += buf;
    std::snprintf(buf, sizeof buf, "3-D point error implied: about %.2f mm RMS (%s)\n",
                  point_error_mm, rating.c_str());
    s += buf;
  }
  if (!solver_summary.empty()) {
    std::snprintf(buf, sizeof buf, "solver: %d iterations, %.2f s, %s\n", iterations, solve_seconds,
                  converged ? "converged" : "NOT converged");
    s += buf;
    std::string line;
    std::stringstream ss(solver_summary);
    while (std::getline(ss, line)) s += "  " + line + "\n";
  }
  s += std::string("verdict: ") + VerdictName(verdict) + "\n";
  for (const auto& reason : reasons) s += "  - " + reason + "\n";
  return s;
}

void WandCalibrationResult::StoreQuality() {
  rig.quality["reprojection_rms_px"] = rms_px;
  rig.quality["wand_samples"] = samples_used;
  rig.quality["wand_length_error_mean_mm"] = length_error_mean_mm;
  rig.quality["wand_length_std_mm"] = length_error_std_mm;
  rig.quality["wand_point_error_mm"] = point_error_mm;
  rig.quality["wand_blob_noise_px"] = blob_noise_px;
  rig.quality["wand_verdict"] = static_cast<double>(static_cast<int>(verdict));
  rig.quality_text["wand_summary"] = {
      std::string(VerdictName(verdict)) + " (" + rating + ")" +
      Fmt(": wand length %+.2f ± %.2f mm against its configured one, ", length_error_mean_mm,
          length_error_std_mm) +
      Fmt("3-D points within about %.2f mm RMS, reprojection %.2f px ", point_error_mm, rms_px) +
      Fmt("(blob noise %.2f px explains %.2f px)", blob_noise_px, expected_rms_px)};
  if (reasons.empty()) {
    rig.quality_text.erase("wand_reasons");
  } else {
    rig.quality_text["wand_reasons"] = reasons;
  }
  for (const CameraWandQuality& q : cameras) {
    auto& cq = rig.camera_quality[q.name];
    cq["reprojection_rms_px"] = q.rms_px;
    cq["wand_samples"] = q.samples;
    cq["wand_outliers"] = q.outliers;
    cq["wand_coverage"] = q.coverage;
    cq["wand_length_std_mm"] = q.length_error_std_mm;
    cq["wand_blob_noise_px"] = q.blob_noise_px;
  }
}

}  // namespace yubi

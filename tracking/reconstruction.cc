#include "tracking/reconstruction.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <queue>

#include "util/check.h"
#include "util/error.h"

namespace yubi {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

}  // namespace

std::string ReconstructionOptions::Check() const {
  return check::First({check::Range("epipolar_px", epipolar_px, 0.01, 100),
                       check::Range("reproj_px", reproj_px, 0.01, 100),
                       check::Range("split_reproj_px", split_reproj_px, 0.01, 100),
                       check::Range("outlier_min_px", outlier_min_px, 0, 100),
                       check::Range("outlier_ratio", outlier_ratio, 1, 1000),
                       check::Range("two_view_epipolar_px", two_view_epipolar_px, 0.01, 100),
                       check::Range("two_view_near_mm", two_view_near_mm, 0, 1e6),
                       check::Range("min_angle_deg", min_angle_deg, 0, 90),
                       check::Range("explained_px", explained_px, 0, 100),
                       check::Range("refine_iterations", refine_iterations, 0, 100),
                       check::That((volume_min.array() < volume_max.array()).all(),
                                   "volume_min must be below volume_max on every axis"),
                       check::Range("split_weight", split_weight, 0, 1),
                       check::Range("min_separation_mm", min_separation_mm, 0, 1000),
                       check::Range("static_frames", static_frames, 0, 1000000),
                       check::Range("static_px", static_px, 0, 100)});
}

Reconstructor::Reconstructor(const Rig& rig, ReconstructionOptions options)
    : rig_(rig), o_(options) {
  if (const std::string p = o_.Check(); !p.empty()) throw InputError("reconstruction: " + p);
  const int n = static_cast<int>(rig_.cameras.size());
  proj_.resize(n);
  centres_.resize(n);
  essential_.resize(size_t(n) * n);
  for (int i = 0; i < n; ++i) {
    proj_[i].leftCols<3>() = rig_.cameras[i].rotation;
    proj_[i].col(3) = rig_.cameras[i].translation;
    centres_[i] = rig_.cameras[i].Center();
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const Eigen::Matrix3d r = rig_.cameras[j].rotation * rig_.cameras[i].rotation.transpose();
      const Eigen::Vector3d t = rig_.cameras[j].translation - r * rig_.cameras[i].translation;
      essential_[size_t(i) * n + j] = Skew(t) * r;
    }
  rays_.resize(n);
  used_.resize(n);
}

// Each blob (or half of a split one) serves one point at most.
bool Reconstructor::Free(int cam, int blob) const { return used_[cam][blob] == 0; }

double Reconstructor::ReprojError(int cam, int blob, const Eigen::Vector3d& X) const {
  Eigen::Vector2d uv;
  if (!rig_.cameras[cam].Project(X, &uv)) return 1e9;
  return (uv - rays_[cam][blob].uv).norm();
}

// The point closest (least squares) to the views' rays.
Eigen::Vector3d Reconstructor::Linear(const std::vector<Point3D::View>& views) const {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& v : views) {
    const PinholeCamera& cam = rig_.cameras[v.camera];
    const Ray2D& ray = rays_[v.camera][v.blob];
    const Eigen::Vector3d d =
        (cam.rotation.transpose() * Eigen::Vector3d(ray.xy.x(), ray.xy.y(), 1)).normalized();
    const Eigen::Matrix3d p = ray.weight * (Eigen::Matrix3d::Identity() - d * d.transpose());
    a += p;
    b += p * centres_[v.camera];
  }
  return a.inverse() * b;  // 3×3: closed form
}

void Reconstructor::Refine(const std::vector<Point3D::View>& views, Eigen::Vector3d* X) const {
  for (int it = 0; it < o_.refine_iterations; ++it) {
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (const auto& v : views) {
      Eigen::Vector2d uv;
      Eigen::Matrix<double, 2, 3> j;
      if (!rig_.cameras[v.camera].Project(*X, &uv, &j)) return;
      const Ray2D& ray = rays_[v.camera][v.blob];
      const Eigen::Vector2d r = uv - ray.uv;
      h += ray.weight * j.transpose() * j;
      g += ray.weight * j.transpose() * r;
    }
    const Eigen::Vector3d step = h.inverse() * g;
    *X -= step;
    if (step.squaredNorm() < 1e-12) break;
  }
}

void Reconstructor::UpdateStatic() {
  if (o_.static_frames <= 0) return;
  const int n = static_cast<int>(rig_.cameras.size());
  static_.resize(n);
  track_of_.resize(n);
  for (int c = 0; c < n; ++c) {
    auto& tracks = static_[c];
    for (auto& t : tracks) t.seen = false;
    track_of_[c].assign(rays_[c].size(), -1);
    for (size_t b = 0; b < rays_[c].size(); ++b) {
      int best = -1;
      double best_d = o_.static_px;
      for (size_t t = 0; t < tracks.size(); ++t) {
        const double d = (tracks[t].uv - rays_[c][b].uv).norm();
        if (!tracks[t].seen && d <= best_d) {
          best_d = d;
          best = static_cast<int>(t);
        }
      }
      if (best < 0) {
        tracks.push_back({rays_[c][b].uv, 0, false, false});
        best = static_cast<int>(tracks.size()) - 1;
      }
      StaticTrack& t = tracks[best];
      t.seen = true;
      ++t.frames;
      track_of_[c][b] = best;
    }
    // Forget what was not seen this frame; keep the list bounded.
    std::vector<StaticTrack> kept;
    std::vector<int> remap(tracks.size(), -1);
    for (size_t t = 0; t < tracks.size(); ++t) {
      if (!tracks[t].seen) continue;
      remap[t] = static_cast<int>(kept.size());
      kept.push_back(tracks[t]);
    }
    tracks.swap(kept);
    for (auto& t : track_of_[c]) t = t >= 0 ? remap[t] : -1;
  }
}

bool Reconstructor::IsStatic(int cam, int blob) const {
  if (o_.static_frames <= 0 || cam >= static_cast<int>(track_of_.size())) return false;
  const int t = track_of_[cam][blob];
  if (t < 0) return false;
  const StaticTrack& s = static_[cam][t];
  return s.frames >= o_.static_frames && !s.in_point;
}

void Reconstructor::MarkStaticUse(const std::vector<Point3D>& points) {
  if (o_.static_frames <= 0) return;
  for (const Point3D& p : points) {
    if (p.cameras() < 3) continue;
    for (const auto& v : p.views) {
      const int t = track_of_[v.camera][v.blob];
      if (t >= 0) static_[v.camera][t].in_point = true;
    }
  }
}

Eigen::Vector3d Reconstructor::Triangulate(const std::vector<Point3D::View>& views) const {
  Eigen::Vector3d X = Linear(views);
  Refine(views, &X);
  return X;
}

// A clean blob within explained_px of where an accepted point projects is that point's marker seen
// less well (a reflection touching it shifts its centroid): it may not make a two-view point behind
// that point. Two markers that close in an image would have merged into one blob, unless the nearer
// one hides the other: a point in front is allowed.
bool Reconstructor::ExplainedByAPoint(const std::vector<Point3D::View>& views,
                                      const Eigen::Vector3d& X,
                                      const std::vector<Point3D>& points) const {
  for (const auto& v : views) {
    // A split half lies close to its partner by nature.
    if (rays_[v.camera][v.blob].weight < 1) continue;
    const PinholeCamera& cam = rig_.cameras[v.camera];
    const double depth = cam.CamFromWorld(X).z();
    for (const Point3D& q : points) {
      if (ReprojError(v.camera, v.blob, q.position) >= o_.explained_px) continue;
      // The new point in front of the accepted one may be what hides it from this camera.
      if (depth < cam.CamFromWorld(q.position).z()) continue;
      return true;
    }
  }
  return false;
}

bool Reconstructor::Evaluate(Candidate* c, bool extend) {
  const int n = static_cast<int>(rig_.cameras.size());
  if (c->views.size() < 2) return false;
  c->X = Linear(c->views);
  for (const auto& v : c->views)
    if (rig_.cameras[v.camera].CamFromWorld(c->X).z() <= 0) return false;
  if (extend) {
    // Gather the other cameras' free blobs that see this point.
    uint32_t have = 0;
    for (const auto& v : c->views) have |= 1u << v.camera;
    bool added = false;
    for (int k = 0; k < n; ++k) {
      if (have & (1u << k)) continue;
      Eigen::Vector2d uv;
      if (!rig_.cameras[k].Project(c->X, &uv)) continue;
      int best = -1;
      double best_d2 = 1e300;
      const auto& rk = rays_[k];
      for (size_t b = 0; b < rk.size(); ++b) {
        if (!Free(k, static_cast<int>(b))) continue;
        const double tol = rk[b].weight < 1 ? o_.split_reproj_px : o_.reproj_px;
        const double d2 = (rk[b].uv - uv).squaredNorm();
        if (d2 < tol * tol && d2 < best_d2) {
          best_d2 = d2;
          best = static_cast<int>(b);
        }
      }
      if (best >= 0) {
        c->views.push_back({k, best});
        added = true;
      }
    }
    if (added) c->X = Linear(c->views);
  } else {
    c->X = Linear(c->views);
  }
  Refine(c->views, &c->X);
  // Drop the worst view while any is out of bounds, or an outlier against the others.
  double err[32];
  while (true) {
    const size_t nv = std::min<size_t>(c->views.size(), 32);
    double worst = 0, sum_sq = 0, worst_px = 0;  // worst: in units of each view's tolerance
    size_t worst_i = 0, worst_clean = 0;
    int clean = 0;
    for (size_t i = 0; i < nv; ++i) {
      const Ray2D& ray = rays_[c->views[i].camera][c->views[i].blob];
      const double e = ReprojError(c->views[i].camera, c->views[i].blob, c->X);
      err[i] = e;
      const double rel = e / (ray.weight < 1 ? o_.split_reproj_px : o_.reproj_px);
      if (ray.weight >= 1) {
        ++clean;
        sum_sq += e * e;
        if (e > worst_px) {
          worst_px = e;
          worst_clean = i;
        }
      }
      if (rel > worst) {
        worst = rel;
        worst_i = i;
      }
    }
    bool drop = worst > 1.0;
    if (!drop && clean > 2) {
      // A clean view far worse than the other clean ones is a wrong blob that happened to fit.
      const double rest_rms = std::sqrt(std::max(0.0, sum_sq - worst_px * worst_px) / (clean - 1));
      if (worst_px > o_.outlier_min_px && worst_px > o_.outlier_ratio * rest_rms) {
        drop = true;
        worst_i = worst_clean;
      }
    }
    if (!drop) {
      double sq = 0;
      for (size_t i = 0; i < nv; ++i) sq += err[i] * err[i];
      c->rms_px = std::sqrt(sq / nv);
      break;
    }
    if (c->views.size() <= 2) return false;
    c->views.erase(c->views.begin() + worst_i);
    c->X = Linear(c->views);
    Refine(c->views, &c->X);
  }
  if ((c->X.array() < o_.volume_min.array()).any() || (c->X.array() > o_.volume_max.array()).any())
    return false;
  if (c->views.size() == 2) {
    if (!o_.allow_two_view) return false;
    // An unsplit merged blob's centroid lies between two markers: with one other view it would
    // make a ghost.
    if (rays_[c->views[0].camera][c->views[0].blob].merged ||
        rays_[c->views[1].camera][c->views[1].blob].merged)
      return false;
    // Two views have one degree of freedom less: hold clean pairs to a stricter error, and a real
    // angle.
    const bool any_split = rays_[c->views[0].camera][c->views[0].blob].weight < 1 ||
                           rays_[c->views[1].camera][c->views[1].blob].weight < 1;
    if (!any_split && c->rms_px > o_.two_view_epipolar_px) return false;
    if (IsStatic(c->views[0].camera, c->views[0].blob) ||
        IsStatic(c->views[1].camera, c->views[1].blob))
      return false;
    const Eigen::Vector3d d0 = (c->X - centres_[c->views[0].camera]).normalized();
    const Eigen::Vector3d d1 = (c->X - centres_[c->views[1].camera]).normalized();
    if (std::acos(std::clamp(d0.dot(d1), -1.0, 1.0)) < o_.min_angle_deg * M_PI / 180) return false;
  }
  c->score = 1000.0 * c->views.size() - c->rms_px;
  std::sort(c->views.begin(), c->views.end(),
            [](const Point3D::View& a, const Point3D::View& b) { return a.camera < b.camera; });
  return true;
}

void Reconstructor::Reconstruct(const std::vector<const std::vector<Observation>*>& observations,
                                std::vector<Point3D>* out) {
  out->clear();
  const int n = static_cast<int>(rig_.cameras.size());
  for (int c = 0; c < n; ++c) {
    rays_[c].clear();
    const std::vector<Observation>* obs =
        c < static_cast<int>(observations.size()) ? observations[c] : nullptr;
    if (obs != nullptr) {
      for (const Observation& o : *obs) {
        const Eigen::Vector2d uv(o.x, o.y);
        const bool split = (o.flags & Observation::kSplit) != 0;
        rays_[c].push_back({rig_.cameras[c].NormalizedFromPixel(uv), uv,
                            (o.flags & Observation::kMerged) != 0 && !split,
                            split ? o_.split_weight : 1.0});
      }
    }
    used_[c].assign(rays_[c].size(), 0);
  }
  UpdateStatic();

  // Proposals from every camera pair; a pair already inside an earlier proposal adds nothing.
  // Buffers are reused from frame to frame: no allocation once they have grown.
  size_t n_cand = 0;
  in_.resize(n);
  for (int c = 0; c < n; ++c) {
    if (in_[c].size() < rays_[c].size()) in_[c].resize(rays_[c].size());
    for (size_t b = 0; b < rays_[c].size(); ++b) in_[c][b].clear();
  }
  auto together = [&](int i, int a, int j, int b) {
    for (int ci : in_[i][a])
      for (int cj : in_[j][b])
        if (ci == cj) return true;
    return false;
  };
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const Eigen::Matrix3d& e = essential_[size_t(i) * n + j];
      const double fi = rig_.cameras[i].fx, fj = rig_.cameras[j].fx;
      for (int a = 0; a < static_cast<int>(rays_[i].size()); ++a) {
        const Eigen::Vector3d xa(rays_[i][a].xy.x(), rays_[i][a].xy.y(), 1);
        const Eigen::Vector3d line_j = e * xa;
        // |x·l| / |l_xy| * f <= tol, compared squared.
        const double tol_j2 = std::pow(o_.epipolar_px / fj, 2) * line_j.head<2>().squaredNorm();
        const double tol_i = o_.epipolar_px / fi;
        for (int b = 0; b < static_cast<int>(rays_[j].size()); ++b) {
          const Eigen::Vector3d xb(rays_[j][b].xy.x(), rays_[j][b].xy.y(), 1);
          const double sj = xb.dot(line_j);
          if (sj * sj > tol_j2) continue;
          const Eigen::Vector3d line_i = e.transpose() * xb;
          const double si = xa.dot(line_i);
          if (si * si > tol_i * tol_i * line_i.head<2>().squaredNorm()) continue;
          if (together(i, a, j, b)) continue;
          if (candidates_.size() <= n_cand) candidates_.resize(n_cand + 1);
          Candidate& cand = candidates_[n_cand];
          cand.views.clear();
          cand.views.push_back({i, a});
          cand.views.push_back({j, b});
          if (!Evaluate(&cand, true)) continue;
          const int id = static_cast<int>(n_cand++);
          for (const auto& v : cand.views) in_[v.camera][v.blob].push_back(id);
        }
      }
    }
  }

  // Best first; a proposal that lost blobs to a better one is re-evaluated with what it has left.
  auto worse = [&](int x, int y) { return candidates_[x].score < candidates_[y].score; };
  heap_.clear();
  for (int i = 0; i < static_cast<int>(n_cand); ++i) heap_.push_back(i);
  std::priority_queue<int, std::vector<int>, decltype(worse)> queue(worse, std::move(heap_));
  // Candidates come out with more views first, so by the first two-view one every multi-view point
  // is known.
  bool multi_view_seen = false;
  while (!queue.empty()) {
    const int id = queue.top();
    queue.pop();
    Candidate& c = candidates_[id];
    bool free = true;
    for (const auto& v : c.views) free = free && Free(v.camera, v.blob);
    if (!free) {
      c.views.erase(std::remove_if(c.views.begin(), c.views.end(),
                                   [&](const Point3D::View& v) { return !Free(v.camera, v.blob); }),
                    c.views.end());
      if (c.views.size() < 2) continue;
      if (Evaluate(&c, true)) queue.push(id);
      continue;
    }
    bool duplicate = false;
    for (const Point3D& q : *out)
      duplicate = duplicate || (q.position - c.X).norm() < o_.min_separation_mm;
    if (duplicate) continue;
    if (c.views.size() == 2 && multi_view_seen) {
      bool near = false;
      for (const Point3D& q : *out)
        near = near || (q.cameras() >= 3 && (q.position - c.X).norm() <= o_.two_view_near_mm);
      if (!near) continue;
    }
    if (c.views.size() == 2 && ExplainedByAPoint(c.views, c.X, *out)) continue;
    Point3D p;
    p.position = c.X;
    p.residual_px = c.rms_px;
    double sq_mm = 0;
    for (const auto& v : c.views) {
      ++used_[v.camera][v.blob];
      p.camera_mask |= 1u << v.camera;
      const PinholeCamera& cam = rig_.cameras[v.camera];
      const Eigen::Vector2d& xy = rays_[v.camera][v.blob].xy;
      const Eigen::Vector3d d =
          (cam.rotation.transpose() * Eigen::Vector3d(xy.x(), xy.y(), 1)).normalized();
      const Eigen::Vector3d w = c.X - centres_[v.camera];
      sq_mm += (w - w.dot(d) * d).squaredNorm();
    }
    p.residual_mm = std::sqrt(sq_mm / c.views.size());
    p.views = c.views;
    multi_view_seen = multi_view_seen || p.cameras() >= 3;
    out->push_back(std::move(p));
  }
  MarkStaticUse(*out);
}

}  // namespace yubi

#include "tracking/reconstruction.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <queue>

namespace yubi {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

}  // namespace

Reconstructor::Reconstructor(const Rig& rig, ReconstructionOptions options)
    : rig_(rig), o_(options) {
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
    const Eigen::Vector3d d = (cam.rotation.transpose() * Eigen::Vector3d(ray.xy.x(), ray.xy.y(), 1)).normalized();
    const Eigen::Matrix3d p = ray.weight * (Eigen::Matrix3d::Identity() - d * d.transpose());
    a += p;
    b += p * centres_[v.camera];
  }
  return a.ldlt().solve(b);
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
    const Eigen::Vector3d step = h.ldlt().solve(g);
    *X -= step;
    if (step.squaredNorm() < 1e-12) break;
  }
}

Eigen::Vector3d Reconstructor::Triangulate(const std::vector<Point3D::View>& views) const {
  Eigen::Vector3d X = Linear(views);
  Refine(views, &X);
  return X;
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
      double best_d2 = 4 * o_.reproj_px * o_.reproj_px;
      const auto& rk = rays_[k];
      for (size_t b = 0; b < rk.size(); ++b) {
        if (used_[k][b]) continue;
        const double d2 = (rk[b].uv - uv).squaredNorm();
        if (d2 < best_d2) {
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
  }
  Refine(c->views, &c->X);
  // Drop the worst view while any is out of bounds, or an outlier against the others.
  while (true) {
    double worst = 0, sum_sq = 0;
    size_t worst_i = 0;
    for (size_t i = 0; i < c->views.size(); ++i) {
      const double e = ReprojError(c->views[i].camera, c->views[i].blob, c->X);
      sum_sq += e * e;
      if (e > worst) {
        worst = e;
        worst_i = i;
      }
    }
    bool drop = worst > o_.reproj_px;
    if (!drop && c->views.size() > 2 && worst > o_.outlier_min_px) {
      const double rest_rms = std::sqrt((sum_sq - worst * worst) / (c->views.size() - 1));
      drop = worst > o_.outlier_ratio * rest_rms;
    }
    if (!drop) break;
    if (c->views.size() <= 2) return false;
    c->views.erase(c->views.begin() + worst_i);
    c->X = Linear(c->views);
    Refine(c->views, &c->X);
  }
  if ((c->X.array() < o_.volume_min.array()).any() || (c->X.array() > o_.volume_max.array()).any())
    return false;
  double sq = 0;
  for (const auto& v : c->views) sq += std::pow(ReprojError(v.camera, v.blob, c->X), 2);
  c->rms_px = std::sqrt(sq / c->views.size());
  if (c->views.size() == 2) {
    if (!o_.allow_two_view) return false;
    // An unsplit merged blob's centroid lies between two markers: with one other view it would
    // make a ghost.
    if (rays_[c->views[0].camera][c->views[0].blob].merged ||
        rays_[c->views[1].camera][c->views[1].blob].merged)
      return false;
    // Two views have one degree of freedom less: hold them to a stricter error, and a real angle.
    if (c->rms_px > o_.two_view_epipolar_px) return false;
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
    const std::vector<Observation>* obs = c < static_cast<int>(observations.size()) ? observations[c] : nullptr;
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

  // Proposals from every camera pair; a pair already inside an earlier proposal adds nothing.
  candidates_.clear();
  std::vector<std::vector<std::vector<int>>> in(n);
  for (int c = 0; c < n; ++c) in[c].assign(rays_[c].size(), {});
  auto together = [&](int i, int a, int j, int b) {
    for (int ci : in[i][a])
      for (int cj : in[j][b])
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
        const double norm_j = std::hypot(line_j.x(), line_j.y());
        for (int b = 0; b < static_cast<int>(rays_[j].size()); ++b) {
          const Eigen::Vector3d xb(rays_[j][b].xy.x(), rays_[j][b].xy.y(), 1);
          const double dj = std::abs(xb.dot(line_j)) / norm_j * fj;
          if (dj > o_.epipolar_px) continue;
          const Eigen::Vector3d line_i = e.transpose() * xb;
          const double di = std::abs(xa.dot(line_i)) / std::hypot(line_i.x(), line_i.y()) * fi;
          if (di > o_.epipolar_px) continue;
          if (together(i, a, j, b)) continue;
          Candidate cand;
          cand.views = {{i, a}, {j, b}};
          if (!Evaluate(&cand, true)) continue;
          const int id = static_cast<int>(candidates_.size());
          for (const auto& v : cand.views) in[v.camera][v.blob].push_back(id);
          candidates_.push_back(std::move(cand));
        }
      }
    }
  }

  // Best first; a proposal that lost blobs to a better one is re-evaluated with what it has left.
  auto worse = [&](int x, int y) { return candidates_[x].score < candidates_[y].score; };
  std::priority_queue<int, std::vector<int>, decltype(worse)> queue(worse);
  for (int i = 0; i < static_cast<int>(candidates_.size()); ++i) queue.push(i);
  while (!queue.empty()) {
    const int id = queue.top();
    queue.pop();
    Candidate& c = candidates_[id];
    bool free = true;
    for (const auto& v : c.views) free = free && !used_[v.camera][v.blob];
    if (!free) {
      std::vector<Point3D::View> left;
      for (const auto& v : c.views)
        if (!used_[v.camera][v.blob]) left.push_back(v);
      if (left.size() < 2) continue;
      c.views = std::move(left);
      if (Evaluate(&c, true)) queue.push(id);
      continue;
    }
    Point3D p;
    p.position = c.X;
    p.residual_px = c.rms_px;
    double sq_mm = 0;
    for (const auto& v : c.views) {
      used_[v.camera][v.blob] = 1;
      p.camera_mask |= 1u << v.camera;
      const PinholeCamera& cam = rig_.cameras[v.camera];
      const Eigen::Vector2d& xy = rays_[v.camera][v.blob].xy;
      const Eigen::Vector3d d = (cam.rotation.transpose() * Eigen::Vector3d(xy.x(), xy.y(), 1)).normalized();
      const Eigen::Vector3d w = c.X - centres_[v.camera];
      sq_mm += (w - w.dot(d) * d).squaredNorm();
    }
    p.residual_mm = std::sqrt(sq_mm / c.views.size());
    p.views = c.views;
    out->push_back(std::move(p));
  }
}

}  // namespace yubi

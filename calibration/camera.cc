#include "calibration/camera.h"

#include <cmath>

namespace yubi {

Eigen::Vector3d PinholeCamera::RotationVector() const {
  const Eigen::AngleAxisd aa(rotation);
  return aa.angle() * aa.axis();
}

void PinholeCamera::SetRotationVector(const Eigen::Vector3d& rvec) {
  const double angle = rvec.norm();
  rotation = angle < 1e-300 ? Eigen::Matrix3d::Identity()
                            : Eigen::AngleAxisd(angle, rvec / angle).toRotationMatrix();
}

bool PinholeCamera::Project(const Eigen::Vector3d& p_world, Eigen::Vector2d* uv,
                            Eigen::Matrix<double, 2, 3>* d_uv_d_point) const {
  const Eigen::Vector3d p = CamFromWorld(p_world);
  if (!(p.z() > 0)) return false;
  const double iz = 1.0 / p.z();
  const double x = p.x() * iz, y = p.y() * iz;
  const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3], k3 = dist[4];
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  (*uv) << fx * xd + cx, fy * yd + cy;
  if (d_uv_d_point != nullptr) {
    const double dradial_dr2 = k1 + r2 * (2 * k2 + 3 * r2 * k3);
    // d(xd, yd) / d(x, y)
    Eigen::Matrix2d dd;
    dd(0, 0) = radial + 2 * x * x * dradial_dr2 + 2 * p1 * y + 6 * p2 * x;
    dd(0, 1) = 2 * x * y * dradial_dr2 + 2 * p1 * x + 2 * p2 * y;
    dd(1, 0) = 2 * x * y * dradial_dr2 + 2 * p1 * x + 2 * p2 * y;
    dd(1, 1) = radial + 2 * y * y * dradial_dr2 + 6 * p1 * y + 2 * p2 * x;
    // d(x, y) / d(p_cam)
    Eigen::Matrix<double, 2, 3> dn;
    dn << iz, 0, -x * iz, 0, iz, -y * iz;
    Eigen::Matrix2d f;
    f << fx, 0, 0, fy;
    *d_uv_d_point = f * dd * dn * rotation;
  }
  return true;
}

Eigen::Vector2d PinholeCamera::PixelFromNormalized(const Eigen::Vector2d& xy) const {
  double xd, yd;
  CameraModel::Distort(dist.data(), xy.x(), xy.y(), &xd, &yd);
  return {fx * xd + cx, fy * yd + cy};
}

Eigen::Vector2d PinholeCamera::NormalizedFromPixel(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d target((uv.x() - cx) / fx, (uv.y() - cy) / fy);
  const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3], k3 = dist[4];
  Eigen::Vector2d xy = target;  // distortion is mild: the distorted point is a good start
  for (int iter = 0; iter < 30; ++iter) {
    const double x = xy.x(), y = xy.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial_dr2 = k1 + r2 * (2 * k2 + 3 * r2 * k3);
    const Eigen::Vector2d d(x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) - target.x(),
                            y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - target.y());
    Eigen::Matrix2d j;
    j(0, 0) = radial + 2 * x * x * dradial_dr2 + 2 * p1 * y + 6 * p2 * x;
    j(0, 1) = 2 * x * y * dradial_dr2 + 2 * p1 * x + 2 * p2 * y;
    j(1, 0) = j(0, 1);
    j(1, 1) = radial + 2 * y * y * dradial_dr2 + 6 * p1 * y + 2 * p2 * x;
    // 2×2 solve in closed form (this runs for every blob of every frame).
    const double det = j(0, 0) * j(1, 1) - j(0, 1) * j(1, 0);
    const Eigen::Vector2d step((j(1, 1) * d.x() - j(0, 1) * d.y()) / det,
                               (j(0, 0) * d.y() - j(1, 0) * d.x()) / det);
    xy -= step;
    if (step.squaredNorm() < 1e-26) break;
  }
  return xy;
}

Eigen::Vector2d PinholeCamera::UndistortPixel(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d xy = NormalizedFromPixel(uv);
  return {fx * xy.x() + cx, fy * xy.y() + cy};
}

Ray PinholeCamera::RayThrough(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d xy = NormalizedFromPixel(uv);
  const Eigen::Vector3d dir_cam(xy.x(), xy.y(), 1.0);
  return {Center(), (rotation.transpose() * dir_cam).normalized()};
}

}  // namespace yubi

#pragma once

#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>

namespace yubi {

// Pinhole camera with OpenCV's distortion model (k1, k2, p1, p2, k3) and a pose cam_from_world:
//   x_cam = R * x_world + t   (millimetres)
//   (x, y) = (x_cam / z_cam, y_cam / z_cam)                        normalised image plane
//   r2 = x² + y²,  radial = 1 + k1 r2 + k2 r2² + k3 r2³
//   xd = x radial + 2 p1 x y + p2 (r2 + 2 x²)
//   yd = y radial + p1 (r2 + 2 y²) + 2 p2 x y
//   u = fx xd + cx,  v = fy yd + cy                                pixels
// Pixels follow OpenCV: the centre of the top-left pixel is (0, 0).
//
// The projection is written once as templates over the scalar type (double, ceres::Jet) so the same
// code serves plain evaluation and Ceres autodiff in bundle adjustment.
struct CameraModel {
  // Applies distortion to a normalised point. dist = {k1, k2, p1, p2, k3}.
  template <typename T>
  static void Distort(const T* dist, const T& x, const T& y, T* xd, T* yd) {
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (dist[0] + r2 * (dist[1] + r2 * dist[4]));
    *xd = x * radial + T(2) * dist[2] * x * y + dist[3] * (r2 + T(2) * x * x);
    *yd = y * radial + dist[2] * (r2 + T(2) * y * y) + T(2) * dist[3] * x * y;
  }

  // Projects a point in the camera frame. intr = {fx, fy, cx, cy}. Returns false behind the camera.
  template <typename T>
  static bool ImgFromCam(const T* intr, const T* dist, const T* p_cam, T* uv) {
    if (!(p_cam[2] > T(0))) return false;
    const T x = p_cam[0] / p_cam[2];
    const T y = p_cam[1] / p_cam[2];
    T xd, yd;
    Distort(dist, x, y, &xd, &yd);
    uv[0] = intr[0] * xd + intr[2];
    uv[1] = intr[1] * yd + intr[3];
    return true;
  }

  // Projects a world point; rvec is the angle-axis rotation of cam_from_world, t its translation.
  template <typename T>
  static bool ImgFromWorld(const T* intr, const T* dist, const T* rvec, const T* t,
                           const T* p_world, T* uv) {
    T p_cam[3];
    ceres::AngleAxisRotatePoint(rvec, p_world, p_cam);
    p_cam[0] += t[0];
    p_cam[1] += t[1];
    p_cam[2] += t[2];
    return ImgFromCam(intr, dist, p_cam, uv);
  }
};

// A ray in the world: origin (the camera centre) and a unit direction.
struct Ray {
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;
};

// One calibrated camera: intrinsics, distortion and pose. Plain data; cheap to copy.
class PinholeCamera {
 public:
  std::string name;
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::array<double, 5> dist{};                            // k1, k2, p1, p2, k3
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // cam_from_world
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();   // cam_from_world, mm

  std::array<double, 4> intrinsics() const { return {fx, fy, cx, cy}; }
  // The angle-axis vector of the rotation.
  Eigen::Vector3d RotationVector() const;
  void SetRotationVector(const Eigen::Vector3d& rvec);

  Eigen::Vector3d CamFromWorld(const Eigen::Vector3d& p_world) const {
    return rotation * p_world + translation;
  }
  // The camera centre in the world.
  Eigen::Vector3d Center() const { return -rotation.transpose() * translation; }

  // Projects a world point to pixels. Returns false when the point is behind the camera.
  // With `d_uv_d_point`, also the 2×3 derivative of the pixel with respect to the world point.
  bool Project(const Eigen::Vector3d& p_world, Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* d_uv_d_point = nullptr) const;

  // Distorted pixel → undistorted normalised image coordinates (x/z, y/z), by Newton iteration.
  // Accurate to well under 1e-6 px anywhere inside the image for realistic distortion.
  Eigen::Vector2d NormalizedFromPixel(const Eigen::Vector2d& uv) const;
  // Normalised (x/z, y/z) → distorted pixel.
  Eigen::Vector2d PixelFromNormalized(const Eigen::Vector2d& xy) const;
  // Distorted pixel → the pixel an ideal pinhole camera with the same fx, fy, cx, cy would see.
  Eigen::Vector2d UndistortPixel(const Eigen::Vector2d& uv) const;
  // The world ray through a (distorted) pixel.
  Ray RayThrough(const Eigen::Vector2d& uv) const;

  bool InImage(const Eigen::Vector2d& uv, double margin = 0) const {
    return uv.x() >= -0.5 + margin && uv.y() >= -0.5 + margin && uv.x() <= width - 0.5 - margin &&
           uv.y() <= height - 0.5 - margin;
  }
};

}  // namespace yubi

#include "calibration/camera.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <random>

#include "calibration/rig.h"

namespace yubi {
namespace {

PinholeCamera RandomCamera(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  PinholeCamera c;
  c.name = "c";
  c.width = 1280;
  c.height = 1024;
  c.fx = 1100 + 50 * u(rng);
  c.fy = c.fx * (1 + 0.01 * u(rng));
  c.cx = 640 + 10 * u(rng);
  c.cy = 512 + 10 * u(rng);
  c.dist = {-0.1 + 0.05 * u(rng), 0.05 * u(rng), 0.001 * u(rng), 0.001 * u(rng), 0.01 * u(rng)};
  c.SetRotationVector(Eigen::Vector3d(u(rng), u(rng), u(rng)) * 1.5);
  c.translation = Eigen::Vector3d(100 * u(rng), 100 * u(rng), 1000 + 100 * u(rng));
  return c;
}

TEST(Camera, ProjectionAgreesWithOpenCv) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  double worst = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const PinholeCamera c = RandomCamera(rng);
    std::vector<cv::Point3d> pts;
    std::vector<Eigen::Vector3d> world;
    while (pts.size() < 40) {
      // Points in front of the camera, within the field of view.
      const Eigen::Vector3d p_cam(400 * u(rng), 300 * u(rng), 900 + 300 * u(rng));
      const Eigen::Vector3d p = c.rotation.transpose() * (p_cam - c.translation);
      world.push_back(p);
      pts.emplace_back(p.x(), p.y(), p.z());
    }
    const Eigen::Vector3d rv = c.RotationVector();
    cv::Mat rvec = (cv::Mat_<double>(3, 1) << rv.x(), rv.y(), rv.z());
    cv::Mat tvec =
        (cv::Mat_<double>(3, 1) << c.translation.x(), c.translation.y(), c.translation.z());
    cv::Mat k = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    cv::Mat d = (cv::Mat_<double>(1, 5) << c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]);
    std::vector<cv::Point2d> cv_uv;
    cv::projectPoints(pts, rvec, tvec, k, d, cv_uv);
    const auto intr = c.intrinsics();
    for (size_t i = 0; i < pts.size(); ++i) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(c.Project(world[i], &uv));
      worst = std::max(worst, (uv - Eigen::Vector2d(cv_uv[i].x, cv_uv[i].y)).norm());
      // The templated form used by the solvers gives the same pixel.
      double uv2[2];
      ASSERT_TRUE(CameraModel::ImgFromWorld(intr.data(), c.dist.data(), rv.data(),
                                            c.translation.data(), world[i].data(), uv2));
      EXPECT_NEAR(uv2[0], uv.x(), 1e-9);
      EXPECT_NEAR(uv2[1], uv.y(), 1e-9);
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(Camera, PointDerivativeMatchesFiniteDifferences) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const PinholeCamera c = RandomCamera(rng);
    const Eigen::Vector3d p =
        c.rotation.transpose() * (Eigen::Vector3d(150, -80, 1000) - c.translation);
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> j;
    ASSERT_TRUE(c.Project(p, &uv, &j));
    for (int k = 0; k < 3; ++k) {
      const double h = 1e-4;
      Eigen::Vector3d dp = Eigen::Vector3d::Zero();
      dp[k] = h;
      Eigen::Vector2d a, b;
      c.Project(p + dp, &a);
      c.Project(p - dp, &b);
      const Eigen::Vector2d num = (a - b) / (2 * h);
      EXPECT_NEAR(num.x(), j(0, k), 1e-6);
      EXPECT_NEAR(num.y(), j(1, k), 1e-6);
    }
  }
}

TEST(Camera, BehindCameraIsRejected) {
  PinholeCamera c;
  c.fx = c.fy = 1000;
  Eigen::Vector2d uv;
  EXPECT_FALSE(c.Project(Eigen::Vector3d(0, 0, -10), &uv));
  EXPECT_FALSE(c.Project(Eigen::Vector3d(0, 0, 0), &uv));
}

TEST(Camera, UndistortInvertsDistortOverWholeImageOfDemoRig) {
  const Rig rig = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml");
  ASSERT_EQ(rig.cameras.size(), 6u);
  for (const PinholeCamera& c : rig.cameras) {
    double worst = 0;
    for (int v = 0; v < c.height; v += 7) {
      for (int u = 0; u < c.width; u += 7) {
        const Eigen::Vector2d uv(u, v);
        const Eigen::Vector2d back = c.PixelFromNormalized(c.NormalizedFromPixel(uv));
        worst = std::max(worst, (back - uv).norm());
      }
    }
    // The corners too.
    for (const Eigen::Vector2d& uv :
         {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(c.width - 0.5, -0.5),
          Eigen::Vector2d(-0.5, c.height - 0.5), Eigen::Vector2d(c.width - 0.5, c.height - 0.5)}) {
      worst = std::max(worst, (c.PixelFromNormalized(c.NormalizedFromPixel(uv)) - uv).norm());
    }
    EXPECT_LT(worst, 1e-6) << c.name;
  }
}

TEST(Camera, CentreAndRayThroughPixel) {
  std::mt19937 rng(11);
  const PinholeCamera c = RandomCamera(rng);
  const Eigen::Vector3d centre = c.Center();
  EXPECT_LT(c.CamFromWorld(centre).norm(), 1e-9);
  const Eigen::Vector3d p =
      c.rotation.transpose() * (Eigen::Vector3d(-200, 120, 950) - c.translation);
  Eigen::Vector2d uv;
  ASSERT_TRUE(c.Project(p, &uv));
  const Ray ray = c.RayThrough(uv);
  EXPECT_NEAR(ray.direction.norm(), 1.0, 1e-12);
  // The point lies on the ray.
  const Eigen::Vector3d to_p = p - ray.origin;
  EXPECT_LT((to_p - to_p.dot(ray.direction) * ray.direction).norm(), 1e-6);
  EXPECT_GT(to_p.dot(ray.direction), 0);
}

}  // namespace
}  // namespace yubi

#include "tracking/triangulation_baseline.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace yubi {

Eigen::Vector3d TriangulateOpenCvBaseline(const Rig& rig, const std::vector<int>& cameras,
                                          const std::vector<Eigen::Vector2d>& pixels) {
  cv::Mat a(2 * static_cast<int>(cameras.size()), 4, CV_64F);
  for (size_t i = 0; i < cameras.size(); ++i) {
    const PinholeCamera& c = rig.cameras[cameras[i]];
    const cv::Mat k = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    const cv::Mat d =
        (cv::Mat_<double>(1, 5) << c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]);
    std::vector<cv::Point2d> in{{pixels[i].x(), pixels[i].y()}}, out;
    cv::undistortPoints(in, out, k, d);
    cv::Matx34d p;
    for (int r = 0; r < 3; ++r) {
      for (int col = 0; col < 3; ++col) p(r, col) = c.rotation(r, col);
      p(r, 3) = c.translation[r];
    }
    for (int col = 0; col < 4; ++col) {
      a.at<double>(2 * i, col) = out[0].x * p(2, col) - p(0, col);
      a.at<double>(2 * i + 1, col) = out[0].y * p(2, col) - p(1, col);
    }
  }
  cv::Mat w, u, vt;
  cv::SVD::compute(a, w, u, vt, cv::SVD::FULL_UV);
  const cv::Mat x = vt.row(3);
  return Eigen::Vector3d(x.at<double>(0) / x.at<double>(3), x.at<double>(1) / x.at<double>(3),
                         x.at<double>(2) / x.at<double>(3));
}

}  // namespace yubi

#pragma once

#include <Eigen/Core>
#include <vector>

#include "calibration/rig.h"

namespace yubi {

// The triangulation a user would write with OpenCV: cv::undistortPoints, then linear N-view DLT
// (SVD of the stacked projection constraints), no refinement. Kept to compare yubi against.
Eigen::Vector3d TriangulateOpenCvBaseline(const Rig& rig, const std::vector<int>& cameras,
                                          const std::vector<Eigen::Vector2d>& pixels);

}  // namespace yubi

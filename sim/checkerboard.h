#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "calibration/camera.h"

namespace yubi {

// A flat printed calibration target: an 8-bit texture on the plane z = 0 of the target's frame.
// Texel (row i, column j) covers x ∈ [j, j+1)·mm_per_texel − origin.x, y ∈ [i, i+1)·mm_per_texel −
// origin.y (mm). Lookups are nearest-texel, so a pattern whose edges fall on texel boundaries (a
// checkerboard with whole texels per square) renders with exact edges: the anti-aliasing comes
// from sampling every pixel an edge crosses densely, not from blurring the texture.
struct PlanarTarget {
  int width = 0, height = 0;  // texels
  double mm_per_texel = 1;
  Eigen::Vector2d origin_mm = Eigen::Vector2d::Zero();  // texture corner (0, 0) is at −origin_mm
  std::vector<uint8_t> texels;                          // row-major, 0 black … 255 white
  // The target's extent in its frame (mm): [min, max) in x and y.
  Eigen::Vector2d min_mm() const { return -origin_mm; }
  Eigen::Vector2d max_mm() const {
    return Eigen::Vector2d(width, height) * mm_per_texel - origin_mm;
  }
};

// A checkerboard of `cols` × `rows` inner corners (OpenCV's pattern size): (cols + 1) × (rows + 1)
// squares, the top-left one black, inside a white margin of `margin_squares` squares (the quiet
// zone a detector needs). Inner corner (r, c) is at (c, r, 0) · square_mm: OpenCV's object points.
PlanarTarget MakeCheckerboardTarget(int cols, int rows, double square_mm, int margin_squares = 1);

// Wraps an arbitrary board image (for example a ChArUco board drawn by OpenCV). `origin_px` is the
// texel position of the target frame's origin.
PlanarTarget MakeImageTarget(std::vector<uint8_t> texels, int width, int height,
                             double mm_per_texel, const Eigen::Vector2d& origin_px);

struct TargetRenderOptions {
  int supersample = 16;      // samples along each axis of a pixel an edge crosses (anti-aliasing)
  double black = 25;         // grey level of black ink
  double white = 215;        // grey level of white paper
  double background = 70;    // grey level around the target
  double shading = 0.15;     // illumination falls off by up to this fraction across the image
  double blur_px = 0.6;      // optics blur, Gaussian sigma (px); 0 turns it off
  double noise_sigma = 2.0;  // sensor noise, grey levels
};

// Renders the target as `cam` (intrinsics and distortion; its pose is ignored) sees it at pose
// `cam_from_target`. Pixel centres follow OpenCV: (0, 0) is the centre of the top-left pixel.
// Deterministic for a given seed. Caches the camera's undistortion grid between calls, so reuse
// one renderer per camera; not thread-safe.
class TargetRenderer {
 public:
  explicit TargetRenderer(const PinholeCamera& cam, TargetRenderOptions options = {});

  // Draws into `image` (resized to width × height, stride = width).
  void Render(const PlanarTarget& target, const Eigen::Isometry3d& cam_from_target, uint64_t seed,
              std::vector<uint8_t>* image) const;

  const PinholeCamera& camera() const { return cam_; }

 private:
  PinholeCamera cam_;
  TargetRenderOptions o_;
  // Undistorted normalised coordinates at the pixel-grid points (x − 0.5, y − 0.5) for
  // x ∈ [0, width], y ∈ [0, height]: subsamples interpolate bilinearly (the map is smooth).
  std::vector<Eigen::Vector2f> grid_;
};

// `n` varied, seeded views of a target for intrinsic calibration: the target's centre lands all
// over the image (and slides until it touches the borders and corners), at distances where
// `keep_visible` spans `min_span`–`max_span` of the image width, tilted by up to ~50° about varied
// axes and rolled. Every point of `keep_visible` (target frame, mm; typically the pattern's outer
// corners) projects at least `margin_px` inside the image.
std::vector<Eigen::Isometry3d> MakeTargetPoses(const PinholeCamera& cam,
                                               const std::vector<Eigen::Vector3d>& keep_visible,
                                               int n, uint64_t seed, double margin_px = 20,
                                               double min_span = 0.35, double max_span = 0.7);

}  // namespace yubi

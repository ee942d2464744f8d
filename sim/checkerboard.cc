#include "sim/checkerboard.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace yubi {

PlanarTarget MakeCheckerboardTarget(int cols, int rows, double square_mm, int margin_squares) {
  // One texel per square keeps every edge on a texel boundary, so nearest lookup is exact.
  PlanarTarget t;
  t.width = cols + 1 + 2 * margin_squares;
  t.height = rows + 1 + 2 * margin_squares;
  t.mm_per_texel = square_mm;
  // Inner corner (0, 0) is the far corner of the first black square.
  t.origin_mm = Eigen::Vector2d(margin_squares + 1, margin_squares + 1) * square_mm;
  t.texels.assign(static_cast<size_t>(t.width) * t.height, 255);
  for (int r = 0; r <= rows; ++r)
    for (int c = 0; c <= cols; ++c)
      if ((r + c) % 2 == 0)
        t.texels[static_cast<size_t>(r + margin_squares) * t.width + c + margin_squares] = 0;
  return t;
}

PlanarTarget MakeImageTarget(std::vector<uint8_t> texels, int width, int height,
                             double mm_per_texel, const Eigen::Vector2d& origin_px) {
  PlanarTarget t;
  t.width = width;
  t.height = height;
  t.mm_per_texel = mm_per_texel;
  t.origin_mm = origin_px * mm_per_texel;
  t.texels = std::move(texels);
  return t;
}

TargetRenderer::TargetRenderer(const PinholeCamera& cam, TargetRenderOptions options)
    : cam_(cam), o_(options) {
  const int w = cam_.width, h = cam_.height;
  grid_.resize(static_cast<size_t>(w + 1) * (h + 1));
  for (int y = 0; y <= h; ++y)
    for (int x = 0; x <= w; ++x)
      grid_[static_cast<size_t>(y) * (w + 1) + x] =
          cam_.NormalizedFromPixel(Eigen::Vector2d(x - 0.5, y - 0.5)).cast<float>();
}

namespace {

// Separable Gaussian blur in place (edges clamp).
void GaussianBlur(std::vector<float>* img, int w, int h, double sigma) {
  const int r = std::max(1, static_cast<int>(std::ceil(3.5 * sigma)));
  std::vector<float> k(2 * r + 1);
  double sum = 0;
  for (int i = -r; i <= r; ++i)
    sum += k[i + r] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (float& v : k) v = static_cast<float>(v / sum);
  std::vector<float> tmp(img->size());
  for (int y = 0; y < h; ++y) {
    const float* row = img->data() + static_cast<size_t>(y) * w;
    float* out = tmp.data() + static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      float s = 0;
      for (int i = -r; i <= r; ++i) s += k[i + r] * row[std::clamp(x + i, 0, w - 1)];
      out[x] = s;
    }
  }
  for (int y = 0; y < h; ++y) {
    float* out = img->data() + static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      float s = 0;
      for (int i = -r; i <= r; ++i)
        s += k[i + r] * tmp[static_cast<size_t>(std::clamp(y + i, 0, h - 1)) * w + x];
      out[x] = s;
    }
  }
}

}  // namespace

void TargetRenderer::Render(const PlanarTarget& target, const Eigen::Isometry3d& cam_from_target,
                            uint64_t seed, std::vector<uint8_t>* image) const {
  const int w = cam_.width, h = cam_.height;
  // A point (u, v, 0) of the target is at u r1 + v r2 + t in the camera: the homography
  // [r1 r2 t] maps target mm to normalised image coordinates, its inverse maps back.
  Eigen::Matrix3d hom;
  hom.col(0) = cam_from_target.linear().col(0);
  hom.col(1) = cam_from_target.linear().col(1);
  hom.col(2) = cam_from_target.translation();
  const Eigen::Matrix3d inv = hom.inverse();
  // Texel coordinates of every pixel-grid point; within one pixel the mapping is smooth enough
  // to interpolate bilinearly.
  const double inv_texel = 1.0 / target.mm_per_texel;
  const double ox = target.origin_mm.x(), oy = target.origin_mm.y();
  std::vector<Eigen::Vector2d> tex(grid_.size());
  std::vector<uint8_t> front(grid_.size());
  for (size_t i = 0; i < grid_.size(); ++i) {
    const Eigen::Vector3d n(grid_[i].x(), grid_[i].y(), 1.0);
    const Eigen::Vector3d q = inv * n;
    // q = (u, v, 1) / depth: only q.z > 0 is in front of the camera.
    front[i] = q.z() > 1e-12;
    if (front[i])
      tex[i] = Eigen::Vector2d((q.x() / q.z() + ox) * inv_texel, (q.y() / q.z() + oy) * inv_texel);
  }
  const double ink = (o_.white - o_.black) / 255.0;
  auto grey_at = [&](int tx, int ty) {
    if (tx < 0 || ty < 0 || tx >= target.width || ty >= target.height) return o_.background;
    return o_.black + ink * target.texels[static_cast<size_t>(ty) * target.width + tx];
  };
  const int s_max = std::max(1, o_.supersample);
  std::vector<float> img(static_cast<size_t>(w) * h);
  const double cxi = 0.5 * (w - 1), cyi = 0.5 * (h - 1);
  const double rmax2 = cxi * cxi + cyi * cyi;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const size_t i00 = static_cast<size_t>(y) * (w + 1) + x, i01 = i00 + 1;
      const size_t i10 = i00 + (w + 1), i11 = i10 + 1;
      double value;
      if (!(front[i00] && front[i01] && front[i10] && front[i11])) {
        value = o_.background;  // the target's plane passes behind the camera here
      } else {
        const Eigen::Vector2d a = tex[i00], b = tex[i01], c = tex[i10], d = tex[i11];
        const Eigen::Vector2d lo = a.cwiseMin(b).cwiseMin(c).cwiseMin(d);
        const Eigen::Vector2d hi = a.cwiseMax(b).cwiseMax(c).cwiseMax(d);
        const int tx0 = static_cast<int>(std::floor(lo.x())),
                  ty0 = static_cast<int>(std::floor(lo.y()));
        const int tx1 = static_cast<int>(std::floor(hi.x())),
                  ty1 = static_cast<int>(std::floor(hi.y()));
        bool uniform = tx0 == tx1 && ty0 == ty1;
        if (!uniform && tx1 - tx0 <= 1 && ty1 - ty0 <= 1) {
          // Straddles texel boundaries but between texels of the same grey: still uniform.
          const double g = grey_at(tx0, ty0);
          uniform = grey_at(tx1, ty0) == g && grey_at(tx0, ty1) == g && grey_at(tx1, ty1) == g;
        }
        if (uniform) {
          value = grey_at(tx0, ty0);
        } else {
          // An edge crosses the pixel: integrate its area by dense sampling, so edge positions
          // are exact to ~1/(2 s) px and their aliasing averages out along the edge.
          const int s = s_max;
          double acc = 0;
          for (int j = 0; j < s; ++j) {
            const double fy = (j + 0.5) / s;
            const Eigen::Vector2d left = a + fy * (c - a), right = b + fy * (d - b);
            for (int k = 0; k < s; ++k) {
              const Eigen::Vector2d t = left + ((k + 0.5) / s) * (right - left);
              acc +=
                  grey_at(static_cast<int>(std::floor(t.x())), static_cast<int>(std::floor(t.y())));
            }
          }
          value = acc / (s * s);
        }
      }
      const double dx = x - cxi, dy = y - cyi;
      const double light = 1.0 - o_.shading * (dx * dx + dy * dy) / rmax2;
      img[static_cast<size_t>(y) * w + x] = static_cast<float>(light * value);
    }
  }
  if (o_.blur_px > 0) GaussianBlur(&img, w, h, o_.blur_px);
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 101);
  std::normal_distribution<float> noise(0.0f, static_cast<float>(o_.noise_sigma));
  image->resize(img.size());
  for (size_t i = 0; i < img.size(); ++i) {
    const float v = img[i] + (o_.noise_sigma > 0 ? noise(rng) : 0.0f);
    (*image)[i] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
  }
}

std::vector<Eigen::Isometry3d> MakeTargetPoses(const PinholeCamera& cam,
                                               const std::vector<Eigen::Vector3d>& keep_visible,
                                               int n, uint64_t seed, double margin_px,
                                               double min_span, double max_span) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 7);
  std::uniform_real_distribution<double> u01(0, 1);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : keep_visible) centre += p;
  centre /= std::max<size_t>(1, keep_visible.size());
  double extent = 0;  // the target's largest size
  for (const auto& p : keep_visible)
    for (const auto& q : keep_visible) extent = std::max(extent, (p - q).norm());
  std::vector<Eigen::Isometry3d> poses;
  PinholeCamera ideal = cam;
  ideal.rotation.setIdentity();
  ideal.translation.setZero();
  int attempts = 0;
  while (static_cast<int>(poses.size()) < n && attempts < 200000) {
    ++attempts;
    // Where the target's centre lands: anywhere, with the image's corners as likely as its middle
    // (a calibration needs the corners to pin down distortion).
    const Eigen::Vector2d px(u01(rng) * cam.width, u01(rng) * cam.height);
    const double span = min_span + (max_span - min_span) * u01(rng);  // of the image width
    const double depth = cam.fx * extent / (span * cam.width);
    const double tilt = (u01(rng) < 0.15 ? 10.0 : 20.0 + 30.0 * u01(rng)) * M_PI / 180.0;
    const double axis_angle = 2 * M_PI * u01(rng);
    const double roll = (u01(rng) - 0.5) * 60.0 * M_PI / 180.0;
    const Eigen::Matrix3d rot =
        Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(axis_angle), std::sin(axis_angle), 0))
            .toRotationMatrix() *
        Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = rot;
    // Slide the target until it is inside the image: centres drawn near an edge end up touching
    // it, which covers the image's borders and corners, where distortion is largest.
    Eigen::Vector2d at = px;
    bool ok = false;
    for (int iter = 0; iter < 6 && !ok; ++iter) {
      const Eigen::Vector2d xy = cam.NormalizedFromPixel(at);
      pose.translation() = depth * Eigen::Vector3d(xy.x(), xy.y(), 1.0) - rot * centre;
      Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
      bool in_front = true;
      for (const auto& p : keep_visible) {
        Eigen::Vector2d uv;
        const Eigen::Vector3d pc = pose * p;
        if (pc.z() < 50 || !ideal.Project(pc, &uv)) {
          in_front = false;
          break;
        }
        lo = lo.cwiseMin(uv);
        hi = hi.cwiseMax(uv);
      }
      if (!in_front) break;
      const Eigen::Vector2d min_ok(margin_px - 0.5, margin_px - 0.5);
      const Eigen::Vector2d max_ok(cam.width - 0.5 - margin_px, cam.height - 0.5 - margin_px);
      if ((hi - lo).x() > (max_ok - min_ok).x() || (hi - lo).y() > (max_ok - min_ok).y()) break;
      const Eigen::Vector2d shift = (min_ok - lo).cwiseMax(0.0) - (hi - max_ok).cwiseMax(0.0);
      ok = shift.norm() == 0.0;
      at += 1.05 * shift;
    }
    if (ok) poses.push_back(pose);
  }
  return poses;
}

}  // namespace yubi

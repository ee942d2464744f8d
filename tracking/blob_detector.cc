#include "tracking/blob_detector.h"

#include <immintrin.h>

#include <Eigen/Dense>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>

#include "util/error.h"

namespace yubi {
namespace {

template <typename Runs>
inline void AddRun(Runs& runs, int y, int x0, int x1) {
  runs.push_back({y, x0, x1, static_cast<int>(runs.size())});
}

// Appends the runs of one row (pixels > thr) to runs. Portable version.
template <typename Runs>
void ScanRowScalar(const uint8_t* row, int x_begin, int width, uint8_t thr, int y, Runs& runs,
                   int open_start) {
  int start = open_start;
  for (int x = x_begin; x < width; ++x) {
    const bool on = row[x] > thr;
    if (on && start < 0) start = x;
    if (!on && start >= 0) {
      AddRun(runs, y, start, x);
      start = -1;
    }
  }
  if (start >= 0) AddRun(runs, y, start, width);
}

// The same with AVX2: 64 pixels per step; dark stretches cost two loads and a test.
template <typename Runs>
__attribute__((target("avx2"))) void ScanRowAvx2(const uint8_t* row, int width, uint8_t thr, int y,
                                                 Runs& runs) {
  const __m256i bias = _mm256_set1_epi8(static_cast<char>(0x80));
  const __m256i t = _mm256_set1_epi8(static_cast<char>(thr ^ 0x80));
  int start = -1;  // a run still open from the previous chunk
  int x = 0;
  for (; x + 64 <= width; x += 64) {
    const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + x));
    const __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + x + 32));
    const __m256i ga = _mm256_cmpgt_epi8(_mm256_xor_si256(a, bias), t);
    const __m256i gb = _mm256_cmpgt_epi8(_mm256_xor_si256(b, bias), t);
    uint64_t m = static_cast<uint32_t>(_mm256_movemask_epi8(ga)) |
                 (static_cast<uint64_t>(static_cast<uint32_t>(_mm256_movemask_epi8(gb))) << 32);
    if (m == 0) {
      if (start >= 0) {
        AddRun(runs, y, start, x);
        start = -1;
      }
      continue;
    }
    int pos = 0;  // bits below pos are consumed
    while (pos < 64) {
      const uint64_t rest = pos == 0 ? m : (m >> pos);
      if (start < 0) {
        if (rest == 0) break;
        pos += __builtin_ctzll(rest);
        start = x + pos;
      } else {
        // Inside a run: find its end (first zero bit from pos).
        const uint64_t zeros = ~rest;
        if (zeros == 0) break;  // all ones: the run goes on into the next chunk
        const int len = __builtin_ctzll(zeros);
        if (pos + len >= 64) break;  // the run goes on into the next chunk
        pos += len;
        AddRun(runs, y, start, x + pos);
        start = -1;
      }
    }
  }
  ScanRowScalar(row, x, width, thr, y, runs, start);
}

bool HaveAvx2() {
  static const bool avx2 = __builtin_cpu_supports("avx2");
  return avx2;
}

}  // namespace

std::string BlobDetectorOptions::SetThreshold(const std::string& text) {
  if (text == "auto") {
    threshold_mode = ThresholdMode::kAuto;
    return "";
  }
  int t = -1;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), t);
  if (ec != std::errc() || end != text.data() + text.size() || t < 0 || t > 254)
    return "'" + text + "' is neither auto nor a grey level 0-254";
  threshold_mode = ThresholdMode::kFixed;
  threshold = t;
  return "";
}

std::string BlobDetectorOptions::Check() const {
  if (threshold < 0 || threshold > 254) return "threshold must be in [0, 254]";
  if (min_step < 1 || min_step > 254) return "min_step must be in [1, 254]";
  if (!(noise_k >= 0 && noise_k <= 100)) return "noise_k must be in [0, 100]";
  if (min_contrast < 0 || min_contrast > 255) return "min_contrast must be in [0, 255]";
  if (!(contrast_k >= 0 && contrast_k <= 100)) return "contrast_k must be in [0, 100]";
  if (!(weight_k >= 0 && weight_k <= 20)) return "weight_k must be in [0, 20]";
  if (!(min_area >= 0) || !(max_area >= min_area)) return "need 0 <= min_area <= max_area";
  if (!(min_roundness >= 0 && min_roundness <= 1)) return "min_roundness must be in [0, 1]";
  if (!(merged_roundness >= 0 && merged_roundness <= 1))
    return "merged_roundness must be in [0, 1]";
  if (max_blobs < 1 || max_blobs > 100000) return "max_blobs must be in [1, 100000]";
  if (max_runs < 1) return "max_runs must be positive";
  if (margin < 0 || margin > 16) return "margin must be in [0, 16]";
  return "";
}

bool BlobMask::Ignored(float x, float y) const {
  if (data_.empty()) return false;
  const int xi = static_cast<int>(std::lround(x)), yi = static_cast<int>(std::lround(y));
  if (xi < 0 || yi < 0 || xi >= width_ || yi >= height_) return false;
  return data_[static_cast<size_t>(yi) * width_ + xi] == 0;
}

void BlobMask::IgnoreDisc(float x, float y, float r) {
  const int x0 = std::max(0, static_cast<int>(std::floor(x - r)));
  const int x1 = std::min(width_ - 1, static_cast<int>(std::ceil(x + r)));
  const int y0 = std::max(0, static_cast<int>(std::floor(y - r)));
  const int y1 = std::min(height_ - 1, static_cast<int>(std::ceil(y + r)));
  for (int yy = y0; yy <= y1; ++yy)
    for (int xx = x0; xx <= x1; ++xx)
      if ((xx - x) * (xx - x) + (yy - y) * (yy - y) <= r * r)
        data_[static_cast<size_t>(yy) * width_ + xx] = 0;
}

void BlobMask::Learn(const std::vector<std::vector<Observation>>& frames, float grow) {
  for (const auto& blobs : frames)
    for (const Observation& o : blobs)
      IgnoreDisc(o.x, o.y, std::sqrt(o.area / static_cast<float>(M_PI)) + grow);
}

void BlobMask::Save(const std::string& path) const {
  cv::Mat m(height_, width_, CV_8UC1);
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) m.at<uint8_t>(y, x) = data_[size_t(y) * width_ + x] ? 255 : 0;
  bool ok = false;
  try {
    ok = cv::imwrite(path, m);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw InputError(path + ": cannot write the mask image");
}

BlobMask BlobMask::Load(const std::string& path) {
  const cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw InputError(path + ": cannot read the mask image (PNG, white = use)");
  BlobMask mask(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      mask.data_[size_t(y) * m.cols + x] = m.at<uint8_t>(y, x) >= 128;
  return mask;
}

BlobDetector::BlobDetector(BlobDetectorOptions options) : o_(options) {
  runs_.reserve(4096);
  acc_.reserve(256);
}

int BlobDetector::Find(int i) {
  while (runs_[i].parent != i) {
    runs_[i].parent = runs_[runs_[i].parent].parent;
    i = runs_[i].parent;
  }
  return i;
}

void BlobDetector::MeasureBackground(const uint8_t* image, int width, int height, int stride) {
  // Runs of 16 neighbouring pixels (one cache line) on a grid of 32 rows × 8 columns over the
  // image: 4096 samples for 256 memory reads. Markers and bright structures cover a small part of
  // them and only ever raise pixels, so the median is the background and the spread of the darker
  // half (median − 15.9th percentile, one σ for Gaussian noise) is its noise. The noise of
  // neighbouring pixels is independent; the light of a structure that covers a run is not, and goes
  // up the upper half where it changes nothing.
  const int rows = std::min(height, 32);
  const int run = std::min(width, 16);
  const int cols = std::max(1, std::min(8, width / run));
  int hist[256] = {0};
  for (int r = 0; r < rows; ++r) {
    const uint8_t* row = image + static_cast<size_t>((2 * r + 1) * height / (2 * rows)) * stride;
    for (int c = 0; c < cols; ++c) {
      const size_t at = static_cast<size_t>((2 * c + 1) * (width - run) / (2 * cols)) & ~size_t{15};
      const uint8_t* p = row + at;
      for (int k = 0; k < run; ++k) ++hist[p[k]];
    }
  }
  const double n = static_cast<double>(rows) * cols * run;
  // The grey level below which a fraction q of the samples lies, read between histogram bins.
  auto quantile = [&](double q) {
    const double want = q * n;
    double below = 0;
    for (int v = 0; v < 256; ++v) {
      if (hist[v] > 0 && below + hist[v] >= want) return v - 0.5 + (want - below) / hist[v];
      below += hist[v];
    }
    return 255.0;
  };
  const double median = std::max(0.0, quantile(0.5));
  stats_.background = static_cast<float>(median);
  stats_.noise = static_cast<float>(std::max(0.5, median - quantile(0.1587)));
}

void BlobDetector::ScanRows(const uint8_t* image, int width, int height, int stride,
                            int threshold) {
  runs_.clear();
  row_start_.resize(height + 1);
  const uint8_t thr = static_cast<uint8_t>(threshold);
  const bool avx2 = HaveAvx2();
  for (int y = 0; y < height; ++y) {
    row_start_[y] = static_cast<int>(runs_.size());
    const uint8_t* row = image + static_cast<size_t>(y) * stride;
    if (avx2) {
      ScanRowAvx2(row, width, thr, y, runs_);
    } else {
      ScanRowScalar(row, 0, width, thr, y, runs_, -1);
    }
    if (static_cast<int>(runs_.size()) > o_.max_runs) {
      // Too much light for markers: keep what we have, say so.
      stats_.run_limit_hit = true;
      for (int yy = y + 1; yy <= height; ++yy) row_start_[yy] = static_cast<int>(runs_.size());
      return;
    }
  }
  row_start_[height] = static_cast<int>(runs_.size());
}

void BlobDetector::Detect(const uint8_t* image, int width, int height, int stride,
                          std::vector<Observation>* out, const BlobMask* mask) {
  DetectImpl(image, width, height, stride, nullptr, out, mask);
}

void BlobDetector::DetectWithBackground(const uint8_t* image, int width, int height, int stride,
                                        float background, float noise,
                                        std::vector<Observation>* out, const BlobMask* mask) {
  const float given[2] = {background, noise};
  DetectImpl(image, width, height, stride, given, out, mask);
}

void BlobDetector::ExtractRegions(const uint8_t* image, int width, int height, int stride,
                                  int margin, RegionFrame* out) const {
  out->background = stats_.background;
  out->noise = stats_.noise;
  out->threshold = stats_.threshold;
  out->boxes.clear();
  out->pixels.clear();
  // acc_ holds the last frame's blobs only when it had runs (Detect returns before it otherwise).
  if (image == nullptr || stats_.runs == 0) return;
  size_t bytes = 0;
  for (const Acc& a : acc_) {
    const int x0 = std::max(0, a.x0 - margin), x1 = std::min(width - 1, a.x1 + margin);
    const int y0 = std::max(0, a.y0 - margin), y1 = std::min(height - 1, a.y1 + margin);
    RegionBox b;
    b.x = static_cast<uint16_t>(x0);
    b.y = static_cast<uint16_t>(y0);
    b.w = static_cast<uint16_t>(x1 - x0 + 1);
    b.h = static_cast<uint16_t>(y1 - y0 + 1);
    out->boxes.push_back(b);
    bytes += size_t(b.w) * b.h;
  }
  out->pixels.resize(bytes);
  uint8_t* p = out->pixels.data();
  for (const RegionBox& b : out->boxes)
    for (int r = 0; r < b.h; ++r, p += b.w)
      std::memcpy(p, image + size_t(b.y + r) * stride + b.x, b.w);
}

void BlobDetector::DetectImpl(const uint8_t* image, int width, int height, int stride,
                              const float* given, std::vector<Observation>* out,
                              const BlobMask* mask) {
  out->clear();
  stats_ = DetectionStats();
  if (image == nullptr || width <= 0 || height <= 0) return;
  if (given != nullptr) {
    stats_.background = given[0];
    stats_.noise = given[1];
  } else {
    MeasureBackground(image, width, height, stride);
  }
  const double noise = stats_.noise;
  int thr = o_.threshold;
  if (o_.threshold_mode == ThresholdMode::kAuto) {
    const double step = std::max<double>(o_.min_step, o_.noise_k * noise);
    thr = static_cast<int>(std::clamp(std::lround(stats_.background + step), 0L, 254L));
  }
  stats_.threshold = thr;
  const double min_contrast = std::max<double>(o_.min_contrast, o_.contrast_k * noise);
  const double weight_floor = o_.weight_k * noise;
  ScanRows(image, width, height, stride, thr);
  stats_.runs = static_cast<int>(runs_.size());
  if (runs_.empty()) return;

  // Join runs that touch runs of the row above (8-connected).
  for (int y = 1; y < height; ++y) {
    int p = row_start_[y - 1];
    const int p_end = row_start_[y];
    for (int r = row_start_[y]; r < row_start_[y + 1]; ++r) {
      const Run& cur = runs_[r];
      while (p < p_end && runs_[p].x1 < cur.x0) ++p;
      for (int q = p; q < p_end && runs_[q].x0 <= cur.x1; ++q) {
        const int a = Find(r), b = Find(q);
        if (a != b) runs_[std::max(a, b)].parent = std::min(a, b);
      }
    }
  }

  // Accumulate each blob's box and binary moments.
  acc_.clear();
  acc_of_root_.assign(runs_.size(), -1);
  for (int i = 0; i < static_cast<int>(runs_.size()); ++i) {
    const int root = Find(i);
    int& a = acc_of_root_[root];
    if (a < 0) {
      a = static_cast<int>(acc_.size());
      acc_.push_back(
          {root, runs_[i].x0, runs_[i].y, runs_[i].x1 - 1, runs_[i].y, 0, 0, 0, 0, 0, 0});
    }
    Acc& s = acc_[a];
    const Run& run = runs_[i];
    const double n = run.x1 - run.x0;
    const double x0 = run.x0, x1 = run.x1 - 1.0;
    const double sum_x = n * (x0 + x1) / 2;
    const double sum_xx = (x1 * (x1 + 1) * (2 * x1 + 1) - (x0 - 1) * x0 * (2 * x0 - 1)) / 6;
    s.x0 = std::min(s.x0, run.x0);
    s.x1 = std::max(s.x1, run.x1 - 1);
    s.y1 = std::max(s.y1, run.y);
    s.area += run.x1 - run.x0;
    s.sx += sum_x;
    s.sy += n * run.y;
    s.sxx += sum_xx;
    s.syy += n * double(run.y) * run.y;
    s.sxy += run.y * sum_x;
  }
  stats_.blobs_found = static_cast<int>(acc_.size());

  // Windows that would overlap a neighbour shrink to the blob's own box.
  const int m = o_.margin;
  auto window_overlaps = [&](size_t i) {
    const Acc& a = acc_[i];
    for (size_t j = 0; j < acc_.size(); ++j) {
      if (j == i) continue;
      const Acc& b = acc_[j];
      if (a.x0 - m <= b.x1 + m && b.x0 - m <= a.x1 + m && a.y0 - m <= b.y1 + m &&
          b.y0 - m <= a.y1 + m)
        return true;
    }
    return false;
  };

  // The frame's typical marker size, to tell two overlapping markers from one.
  areas_.clear();
  for (const Acc& a : acc_)
    if (a.area >= o_.min_area && a.area <= o_.max_area) areas_.push_back(a.area);
  float median_area = 0;
  if (areas_.size() >= 3) {
    std::nth_element(areas_.begin(), areas_.begin() + areas_.size() / 2, areas_.end());
    median_area = static_cast<float>(areas_[areas_.size() / 2]);
  }

  for (size_t i = 0; i < acc_.size(); ++i) {
    const Acc& a = acc_[i];
    if (a.area < o_.min_area || a.area > o_.max_area) {
      ++stats_.rejected_area;
      continue;
    }
    // Shape from the second moments of the thresholded pixels.
    const double n = a.area;
    const double mx = a.sx / n, my = a.sy / n;
    const double cxx = a.sxx / n - mx * mx + 1.0 / 12, cyy = a.syy / n - my * my + 1.0 / 12;
    const double cxy = a.sxy / n - mx * my;
    const double tr = cxx + cyy, det = cxx * cyy - cxy * cxy;
    const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
    const double l1 = tr / 2 + disc, l2 = std::max(0.0, tr / 2 - disc);
    const float roundness = l1 > 0 ? static_cast<float>(std::sqrt(l2 / l1)) : 1.0f;
    if (roundness < o_.min_roundness) {
      ++stats_.rejected_shape;
      continue;
    }
    const int mm = window_overlaps(i) ? 0 : m;
    const int wx0 = std::max(0, a.x0 - mm), wx1 = std::min(width - 1, a.x1 + mm);
    const int wy0 = std::max(0, a.y0 - mm), wy1 = std::min(height - 1, a.y1 + mm);
    // Local background: a plane fitted to the window's border pixels that are not marker light (a
    // window clipped by the image edge may have the blob itself on its border), so that a sloped
    // background or a nearby glow does not pull the centroid. Coordinates are taken about the
    // window's centre.
    const double xc = 0.5 * (wx0 + wx1), yc = 0.5 * (wy0 + wy1);
    double bn = 0, bx = 0, by = 0, bxx = 0, byy = 0, bxy = 0, bv = 0, bvx = 0, bvy = 0;
    auto border = [&](int x, int y) {
      const int v = image[size_t(y) * stride + x];
      if (v > thr) return;
      const double dx = x - xc, dy = y - yc;
      bn += 1;
      bx += dx;
      by += dy;
      bxx += dx * dx;
      byy += dy * dy;
      bxy += dx * dy;
      bv += v;
      bvx += v * dx;
      bvy += v * dy;
    };
    for (int x = wx0; x <= wx1; ++x) {
      border(x, wy0);
      if (wy1 != wy0) border(x, wy1);
    }
    for (int y = wy0 + 1; y < wy1; ++y) {
      border(wx0, y);
      if (wx1 != wx0) border(wx1, y);
    }
    double b0 = bn > 0 ? bv / bn : stats_.background, gx = 0, gy = 0;
    if (bn >= 8 && mm > 0) {
      Eigen::Matrix3d A;
      A << bn, bx, by, bx, bxx, bxy, by, bxy, byy;
      const Eigen::Vector3d rhs(bv, bvx, bvy);
      const Eigen::Vector3d plane = A.ldlt().solve(rhs);
      if (plane.allFinite()) {
        b0 = plane[0];
        gx = plane[1];
        gy = plane[2];
      }
    }
    double w = 0, wx = 0, wy = 0, wxx = 0, wyy = 0, wxy = 0;
    int peak = 0;
    bool saturated = false;
    for (int y = wy0; y <= wy1; ++y) {
      const uint8_t* row = image + size_t(y) * stride;
      const double row_bg = b0 + gy * (y - yc);
      double rw = 0, rwx = 0, rwxx = 0;
      for (int x = wx0; x <= wx1; ++x) {
        const int v = row[x];
        // Without a margin only the blob's own light counts (a neighbour is close).
        if (mm == 0 && v <= thr) continue;
        const double d = v - (row_bg + gx * (x - xc));
        peak = std::max(peak, v);
        saturated = saturated || v == 255;
        // Only light that stands out of the noise: the rest adds noise, not position.
        if (d <= weight_floor) continue;
        rw += d;
        rwx += d * x;
        rwxx += d * x * x;
      }
      w += rw;
      wx += rwx;
      wy += rw * y;
      wxx += rwxx;
      wyy += rw * y * y;
      wxy += rwx * y;
    }
    if (!(w > 0)) {
      ++stats_.rejected_contrast;
      continue;
    }
    Observation o;
    o.x = static_cast<float>(wx / w);
    o.y = static_cast<float>(wy / w);
    const double local_bg = b0 + gx * (o.x - xc) + gy * (o.y - yc);
    o.area = static_cast<float>(a.area);
    o.peak = static_cast<float>(peak - local_bg);
    o.roundness = roundness;
    if (o.peak < min_contrast) {
      ++stats_.rejected_contrast;
      continue;
    }
    if (mask != nullptr && mask->Ignored(o.x, o.y)) {
      ++stats_.rejected_mask;
      continue;
    }
    if (saturated) o.flags |= Observation::kSaturated;
    if (a.x0 == 0 || a.y0 == 0 || a.x1 == width - 1 || a.y1 == height - 1)
      o.flags |= Observation::kClipped;
    const bool elongated = roundness < o_.merged_roundness && a.area >= o_.merged_min_area;
    // Larger than the frame's markers and not quite round: two markers one behind the other. Not
    // for a saturated blob, whose size says how bright it is (a near or strong LED, blooming) more
    // than how many it holds; its cores say that.
    const bool oversized = !saturated && median_area > 0 && a.area >= o_.merged_min_area &&
                           a.area > o_.merged_area_ratio * median_area &&
                           roundness < o_.merged_area_roundness;
    // A saturated blob may be several LEDs or markers whose blooming joined them: its saturated
    // cores tell. (Unsaturated markers that overlap have one core where they overlap, and are
    // told apart by their shape below.)
    if (o_.split_merged && saturated && a.area >= o_.merged_min_area &&
        SplitAtCores(image, width, height, stride, a, local_bg, peak, o, out))
      continue;
    if (elongated || oversized) {
      o.flags |= Observation::kMerged;
      if (o_.split_merged) {
        // Two equal discs a distance 2d apart along the major axis: the weighted variance along it
        // exceeds the one across it by d². Each half is placed at centroid ± d.
        const double vx = wxx / w - double(o.x) * o.x, vy = wyy / w - double(o.y) * o.y;
        const double vxy = wxy / w - double(o.x) * o.y;
        const double t2 = (vx + vy) / 2,
                     dd = std::sqrt(std::max(0.0, (vx - vy) * (vx - vy) / 4 + vxy * vxy));
        const double major = t2 + dd, minor = t2 - dd;
        const double half = std::sqrt(std::max(0.0, major - minor));
        double ux = 1, uy = 0;
        if (dd > 1e-12) {
          const double ang = 0.5 * std::atan2(2 * vxy, vx - vy);
          ux = std::cos(ang);
          uy = std::sin(ang);
        }
        Observation h1 = o, h2 = o;
        h1.flags |= Observation::kSplit;
        h2.flags |= Observation::kSplit;
        h1.area = h2.area = o.area / 2;
        h1.x = static_cast<float>(o.x + half * ux);
        h1.y = static_cast<float>(o.y + half * uy);
        h2.x = static_cast<float>(o.x - half * ux);
        h2.y = static_cast<float>(o.y - half * uy);
        out->push_back(h1);
        out->push_back(h2);
        continue;
      }
    }
    out->push_back(o);
  }
  if (static_cast<int>(out->size()) > o_.max_blobs) {
    std::stable_sort(out->begin(), out->end(),
                     [](const Observation& p, const Observation& q) { return p.area > q.area; });
    stats_.dropped_over_max = static_cast<int>(out->size()) - o_.max_blobs;
    out->resize(o_.max_blobs);
  }
}

bool BlobDetector::SplitAtCores(const uint8_t* image, int width, int height, int stride,
                                const Acc& a, double bg, int peak, const Observation& whole,
                                std::vector<Observation>* out) {
  // The cores: the blob's saturated pixels. Separate LEDs whose halos joined them at the threshold
  // still have saturated cores of their own; one oval or blooming LED has one.
  const int level = 255;
  const int bw = a.x1 - a.x0 + 1, bh = a.y1 - a.y0 + 1;
  core_label_.assign(static_cast<size_t>(bw) * bh, -1);
  cores_.clear();
  constexpr int kMinCorePixels = 3;
  for (int y = a.y0; y <= a.y1; ++y)
    for (int x = a.x0; x <= a.x1; ++x) {
      const size_t li = size_t(y - a.y0) * bw + (x - a.x0);
      if (core_label_[li] != -1 || image[size_t(y) * stride + x] < level) continue;
      // Flood fill one core (8-connected).
      const int label = static_cast<int>(cores_.size());
      Core c{0, 0, 0, false};
      stack_.clear();
      stack_.push_back(static_cast<int>(li));
      core_label_[li] = label;
      while (!stack_.empty()) {
        const int k = stack_.back();
        stack_.pop_back();
        const int kx = k % bw, ky = k / bw;
        c.n += 1;
        c.sx += kx + a.x0;
        c.sy += ky + a.y0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int nx = kx + dx, ny = ky + dy;
            if (nx < 0 || ny < 0 || nx >= bw || ny >= bh) continue;
            const size_t ni = size_t(ny) * bw + nx;
            if (core_label_[ni] != -1) continue;
            if (image[size_t(ny + a.y0) * stride + nx + a.x0] < level) continue;
            core_label_[ni] = label;
            stack_.push_back(static_cast<int>(ni));
          }
      }
      cores_.push_back(c);
    }
  // A core stands on its own only where the light dips well below the core level between it and
  // every larger core (separate LEDs have darker halo between them; noise at the edge of one
  // saturated plateau makes islands with no dip).
  std::vector<size_t>& order = core_order_;
  order.clear();
  // A core of its own: large enough, and not joined to a larger one.
  auto stands = [&](const Core& c) { return !c.joined && c.n >= kMinCorePixels; };
  for (size_t k = 0; k < cores_.size(); ++k)
    if (stands(cores_[k])) order.push_back(k);
  std::sort(order.begin(), order.end(),
            [&](size_t p, size_t q) { return cores_[p].n > cores_[q].n; });
  const double dip = level - 0.2 * (level - bg);
  auto min_between = [&](const Core& p, const Core& q) {
    const double px = p.sx / p.n, py = p.sy / p.n, qx = q.sx / q.n, qy = q.sy / q.n;
    const int steps = std::max(1, static_cast<int>(std::ceil(2 * std::hypot(qx - px, qy - py))));
    int lowest = 255;
    for (int i = 0; i <= steps; ++i) {
      const double t = static_cast<double>(i) / steps;
      const int x = std::clamp(static_cast<int>(std::lround(px + t * (qx - px))), 0, width - 1);
      const int y = std::clamp(static_cast<int>(std::lround(py + t * (qy - py))), 0, height - 1);
      lowest = std::min<int>(lowest, image[size_t(y) * stride + x]);
    }
    return lowest;
  };
  for (size_t i = 0; i < order.size(); ++i) {
    Core& c = cores_[order[i]];
    for (size_t j = 0; j < i && !c.joined; ++j) {
      const Core& bigger = cores_[order[j]];
      if (stands(bigger) && min_between(c, bigger) > dip) c.joined = true;
    }
  }
  int big = 0;
  for (const Core& c : cores_) big += stands(c);
  if (big < 2) return false;
  // Every pixel of the blob above a quarter of its height goes to the nearest core (nearest to its
  // edge: the distance to its centre less its radius), and each part is measured on its own with
  // the light above that level. Lower, the neighbours' halos would pull each part towards them;
  // higher, a saturated part would be little more than its flat core.
  const double half = bg + 0.25 * (std::min(peak, 255) - bg);
  parts_.assign(cores_.size(), Part{});
  for (int y = a.y0; y <= a.y1; ++y)
    for (int x = a.x0; x <= a.x1; ++x) {
      const int v = image[size_t(y) * stride + x];
      if (v <= half) continue;
      int best = -1;
      double best_d = 1e300;
      for (size_t k = 0; k < cores_.size(); ++k) {
        const Core& c = cores_[k];
        if (!stands(c)) continue;
        const double d = std::hypot(x - c.sx / c.n, y - c.sy / c.n) - std::sqrt(c.n / M_PI);
        if (d < best_d) {
          best_d = d;
          best = static_cast<int>(k);
        }
      }
      Part& p = parts_[best];
      const double wgt = v - half;
      p.w += wgt;
      p.wx += wgt * x;
      p.wy += wgt * y;
      p.n += 1;
      p.peak = std::max(p.peak, v);
    }
  for (size_t k = 0; k < cores_.size(); ++k) {
    const Part& p = parts_[k];
    if (!stands(cores_[k]) || !(p.w > 0)) continue;
    Observation o = whole;
    o.x = static_cast<float>(p.wx / p.w);
    o.y = static_cast<float>(p.wy / p.w);
    o.area = static_cast<float>(p.n);
    o.peak = static_cast<float>(p.peak - bg);
    o.flags |= Observation::kMerged | Observation::kSplit;
    if (p.peak < 255) o.flags &= ~Observation::kSaturated;
    out->push_back(o);
  }
  return true;
}

}  // namespace yubi

// Blob detection on real IR camera frames made by others (a ceiling camera, 1600×1200, IR-pass
// filter, LEDs from 4-px dim spots to saturated, blooming 80-px ones), measured without ground
// truth: a T of four LEDs has its centre LED exactly at the midpoint of the two outer ones, so
// |centre − (outer₁ + outer₂)/2| measures the centroid error (≈ √1.5 × one centroid's). yubi's
// detector with its default options is compared, in the same test, with two OpenCV methods on the
// same frames: SimpleBlobDetector with the settings the frames' authors used, and a threshold +
// connected components + background-subtracted intensity-weighted centroid.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "tracking/blob_detector.h"
#include "util/testing/real_data.h"

namespace yubi {
namespace {

struct Frame {
  const char* file;
  int blobs;  // the LEDs in the frame, as the data's description counts them
};
// f111_cam1_detect_fail holds four very bright LEDs whose blooming merges them: no count is asked.
const Frame kFrames[] = {{"2_markers_diff_01.png", 7},
                         {"2_markers_same_01.png", 8},
                         {"image_15.png", 4},
                         {"image_17.png", 4},
                         {"f111_cam1_detect_fail.png", -1}};

using Points = std::vector<cv::Point2d>;

// The T's midpoint errors in one frame: every triple (a, c, b) with c within 2 px of the midpoint
// of a and b, 20–90 px apart (the T's outer LEDs at this camera's distance), each blob used once.
std::vector<double> MidpointErrors(const Points& p) {
  struct Triple {
    double err;
    int a, b, c;
  };
  std::vector<Triple> all;
  for (size_t a = 0; a < p.size(); ++a)
    for (size_t b = a + 1; b < p.size(); ++b) {
      const double len = cv::norm(p[a] - p[b]);
      if (len < 20 || len > 90) continue;
      const cv::Point2d mid = (p[a] + p[b]) * 0.5;
      for (size_t c = 0; c < p.size(); ++c) {
        if (c == a || c == b) continue;
        const double e = cv::norm(p[c] - mid);
        if (e < 2.0) all.push_back({e, int(a), int(b), int(c)});
      }
    }
  std::sort(all.begin(), all.end(), [](const Triple& x, const Triple& y) { return x.err < y.err; });
  std::vector<bool> used(p.size(), false);
  std::vector<double> out;
  for (const Triple& t : all) {
    if (used[t.a] || used[t.b] || used[t.c]) continue;
    used[t.a] = used[t.b] = used[t.c] = true;
    out.push_back(t.err);
  }
  return out;
}

struct Figures {
  int ts = 0;
  double median = 0, rms = 0, max = 0;
};

Figures Summarise(std::vector<double> e) {
  Figures f;
  f.ts = static_cast<int>(e.size());
  if (e.empty()) return f;
  std::sort(e.begin(), e.end());
  f.median = e[e.size() / 2];
  double s = 0;
  for (double v : e) s += v * v;
  f.rms = std::sqrt(s / e.size());
  f.max = e.back();
  return f;
}

cv::SimpleBlobDetector::Params AuthorsParams(const std::string& path) {
  const YAML::Node n = YAML::LoadFile(path);
  cv::SimpleBlobDetector::Params p;
  p.blobColor = static_cast<uchar>(n["blobColor"].as<int>());
  p.filterByArea = n["filterByArea"].as<bool>();
  p.filterByCircularity = n["filterByCircularity"].as<bool>();
  p.filterByColor = n["filterByColor"].as<bool>();
  p.filterByConvexity = n["filterByConvexity"].as<bool>();
  p.filterByInertia = n["filterByInertia"].as<bool>();
  p.minArea = n["minArea"].as<float>();
  p.maxArea = n["maxArea"].as<float>();
  p.minCircularity = n["minCircularity"].as<float>();
  p.maxCircularity = n["maxCircularity"].as<float>();
  p.minConvexity = n["minConvexity"].as<float>();
  p.maxConvexity = n["maxConvexity"].as<float>();
  p.minInertiaRatio = n["minInertiaRatio"].as<float>();
  p.maxInertiaRatio = n["maxInertiaRatio"].as<float>();
  p.minThreshold = n["minThreshold"].as<float>();
  p.maxThreshold = n["maxThreshold"].as<float>();
  p.thresholdStep = n["thresholdStep"].as<float>();
  p.minDistBetweenBlobs = n["minDistBetweenBlobs"].as<float>();
  // The file writes this one as a Python long ("!!python/long '2'").
  p.minRepeatability = static_cast<size_t>(std::stoul(n["minRepeatability"].Scalar()));
  return p;
}

// Threshold at 60, 8-connected components of at least 4 px, and for each the intensity-weighted
// mean of (grey − background) over its box grown by 3 px, the background the median of that box's
// border.
Points ComponentsCentroids(const cv::Mat& img) {
  cv::Mat bin, labels, stats, cents;
  cv::threshold(img, bin, 60, 255, cv::THRESH_BINARY);
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, cents, 8);
  Points out;
  for (int i = 1; i < n; ++i) {
    if (stats.at<int>(i, cv::CC_STAT_AREA) < 4) continue;
    const int g = 3;
    const int x0 = std::max(0, stats.at<int>(i, cv::CC_STAT_LEFT) - g);
    const int y0 = std::max(0, stats.at<int>(i, cv::CC_STAT_TOP) - g);
    const int x1 = std::min(img.cols - 1, stats.at<int>(i, cv::CC_STAT_LEFT) +
                                              stats.at<int>(i, cv::CC_STAT_WIDTH) - 1 + g);
    const int y1 = std::min(img.rows - 1, stats.at<int>(i, cv::CC_STAT_TOP) +
                                              stats.at<int>(i, cv::CC_STAT_HEIGHT) - 1 + g);
    std::vector<int> border;
    for (int x = x0; x <= x1; ++x) {
      border.push_back(img.at<uchar>(y0, x));
      border.push_back(img.at<uchar>(y1, x));
    }
    for (int y = y0; y <= y1; ++y) {
      border.push_back(img.at<uchar>(y, x0));
      border.push_back(img.at<uchar>(y, x1));
    }
    std::nth_element(border.begin(), border.begin() + border.size() / 2, border.end());
    const double bg = border[border.size() / 2];
    double w = 0, wx = 0, wy = 0;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double d = std::max(0.0, img.at<uchar>(y, x) - bg);
        w += d;
        wx += d * x;
        wy += d * y;
      }
    if (w > 0) out.push_back({wx / w, wy / w});
  }
  return out;
}

TEST(BlobDetectorRealFrames, DefaultOptionsCountTheLedsAndBeatOpenCvOnTheMidpointMeasure) {
  YUBI_REQUIRE_REAL_DATA(dir, "ir_frames");
  YUBI_REQUIRE_REAL_DATA(params_file, "ir_frames/f111_detector_default.yaml");
  BlobDetector yubi_detector;  // the defaults: nothing tuned for this camera
  const cv::Ptr<cv::SimpleBlobDetector> opencv_detector =
      cv::SimpleBlobDetector::create(AuthorsParams(params_file));
  std::vector<double> err_yubi, err_sbd, err_cc;
  int counted = 0, right = 0;
  for (const Frame& f : kFrames) {
    const std::string path = dir + "/" + f.file;
    const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(img.empty()) << path;
    std::vector<Observation> obs;
    yubi_detector.Detect(img.data, img.cols, img.rows, static_cast<int>(img.step), &obs);
    Points py;
    for (const Observation& o : obs) py.push_back({o.x, o.y});
    std::vector<cv::KeyPoint> kps;
    opencv_detector->detect(img, kps);
    Points ps;
    for (const cv::KeyPoint& k : kps) ps.push_back(k.pt);
    const Points pc = ComponentsCentroids(img);
    const auto ey = MidpointErrors(py), es = MidpointErrors(ps), ec = MidpointErrors(pc);
    err_yubi.insert(err_yubi.end(), ey.begin(), ey.end());
    err_sbd.insert(err_sbd.end(), es.begin(), es.end());
    err_cc.insert(err_cc.end(), ec.begin(), ec.end());
    auto list = [](const std::vector<double>& e) {
      std::string s;
      for (double v : e) s += " " + std::to_string(v).substr(0, 5);
      return s;
    };
    std::printf(
        "%-26s expected %2d   yubi %3zu blobs, T%s   SimpleBlobDetector %3zu, T%s   "
        "components %3zu, T%s\n",
        f.file, f.blobs, obs.size(), list(ey).c_str(), ps.size(), list(es).c_str(), pc.size(),
        list(ec).c_str());
    if (f.blobs >= 0) {
      ++counted;
      right += static_cast<int>(obs.size()) == f.blobs;
      EXPECT_EQ(static_cast<int>(obs.size()), f.blobs) << f.file;
    }
    EXPECT_FALSE(yubi_detector.stats().run_limit_hit) << f.file;
  }
  const Figures y = Summarise(err_yubi), s = Summarise(err_sbd), c = Summarise(err_cc);
  std::printf("midpoint measure (px)         T   median     RMS     max\n");
  std::printf("yubi (defaults)             %3d  %7.3f %7.3f %7.3f\n", y.ts, y.median, y.rms, y.max);
  std::printf("OpenCV SimpleBlobDetector   %3d  %7.3f %7.3f %7.3f\n", s.ts, s.median, s.rms, s.max);
  std::printf("OpenCV components+weighted  %3d  %7.3f %7.3f %7.3f\n", c.ts, c.median, c.rms, c.max);
  EXPECT_EQ(right, counted);
  // yubi finds every T the better OpenCV method finds, and measures them at least as precisely.
  ASSERT_GT(s.ts + c.ts, 0);
  EXPECT_GE(y.ts, std::max(s.ts, c.ts));
  EXPECT_LE(y.rms, std::min(s.rms, c.rms));
}

// A frame with no marker but a bright floor pattern, noise and a sloped background: made from a
// real frame by painting its LEDs out with the surrounding background, so that what is left is the
// camera's own background. Nothing of it is a marker.
TEST(BlobDetectorRealFrames, TheBackgroundAloneGivesNoBlob) {
  YUBI_REQUIRE_REAL_DATA(path, "ir_frames/image_15.png");
  cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty()) << path;
  // Paint out everything clearly brighter than its neighbourhood (the LEDs and their halos).
  cv::Mat bg;
  cv::medianBlur(img, bg, 31);
  cv::Mat bright = img > bg + 25;
  cv::dilate(bright, bright, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(25, 25)));
  bg.copyTo(img, bright);
  BlobDetector det;
  std::vector<Observation> obs;
  det.Detect(img.data, img.cols, img.rows, static_cast<int>(img.step), &obs);
  EXPECT_EQ(obs.size(), 0u);
  EXPECT_FALSE(det.stats().run_limit_hit);
}

}  // namespace
}  // namespace yubi

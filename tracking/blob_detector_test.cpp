#include "tracking/blob_detector.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "sim/world.h"

namespace yubi {
namespace {

constexpr int kW = 640, kH = 480;

struct Disc {
  Eigen::Vector2d uv;
  double radius;
};

std::vector<uint8_t> Render(const std::vector<Disc>& discs, double noise_sigma, uint32_t seed,
                            int w = kW, int h = kH) {
  std::vector<uint8_t> img(size_t(w) * h);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(8, noise_sigma);
  for (auto& p : img) p = noise_sigma > 0 ? uint8_t(std::clamp(std::lround(n(rng)), 0L, 255L)) : 8;
  for (const Disc& d : discs) DrawMarkerDisc(img.data(), w, h, w, d.uv, d.radius, 220, 0.6);
  return img;
}

// Matches each disc to the nearest observation; returns the RMS centroid error.
double CentroidRms(const std::vector<Disc>& discs, const std::vector<Observation>& obs) {
  double s = 0;
  for (const Disc& d : discs) {
    double best = 1e9;
    for (const Observation& o : obs) best = std::min(best, (Eigen::Vector2d(o.x, o.y) - d.uv).norm());
    s += best * best;
  }
  return std::sqrt(s / discs.size());
}

std::vector<Disc> RandomDiscs(std::mt19937& rng, double diameter, int n) {
  std::vector<Disc> discs;
  std::uniform_real_distribution<double> ux(40, kW - 40), uy(40, kH - 40);
  while (static_cast<int>(discs.size()) < n) {
    const Eigen::Vector2d uv(ux(rng), uy(rng));
    bool clear = true;
    for (const Disc& d : discs) clear = clear && (d.uv - uv).norm() > diameter + 12;
    if (clear) discs.push_back({uv, diameter / 2});
  }
  return discs;
}

TEST(BlobDetector, CentroidAccuracyNoiseOffAndDemoNoise) {
  std::mt19937 rng(4);
  BlobDetector det;
  std::vector<Observation> obs;
  for (double diameter : {4.0, 6.0, 10.0, 16.0, 22.0, 30.0}) {
    double sq_off = 0, sq_noise = 0;
    int n = 0;
    for (int rep = 0; rep < 6; ++rep) {
      const auto discs = RandomDiscs(rng, diameter, 6);
      auto img = Render(discs, 0, rep);
      det.Detect(img.data(), kW, kH, kW, &obs);
      ASSERT_EQ(obs.size(), discs.size()) << diameter;
      sq_off += std::pow(CentroidRms(discs, obs), 2);
      img = Render(discs, 2.0, rep + 100);
      det.Detect(img.data(), kW, kH, kW, &obs);
      ASSERT_EQ(obs.size(), discs.size()) << diameter;
      sq_noise += std::pow(CentroidRms(discs, obs), 2);
      ++n;
      for (const Observation& o : obs) {
        EXPECT_GT(o.roundness, 0.8f);
        EXPECT_EQ(o.flags & Observation::kMerged, 0);
      }
    }
    EXPECT_LE(std::sqrt(sq_off / n), 0.03) << "noise off, diameter " << diameter;
    EXPECT_LE(std::sqrt(sq_noise / n), 0.1) << "noise 2, diameter " << diameter;
  }
}

TEST(BlobDetector, AgreesWithOpenCvConnectedComponents) {
  // Random bright specks and shapes, with runs crossing the 64-pixel chunks of the SIMD scan.
  std::mt19937 rng(9);
  for (int trial = 0; trial < 20; ++trial) {
    cv::Mat img(97, 333, CV_8UC1, cv::Scalar(5));
    std::uniform_int_distribution<int> ux(0, 332), uy(0, 96), ur(0, 6), uv(41, 255);
    for (int k = 0; k < 40; ++k)
      cv::circle(img, {ux(rng), uy(rng)}, ur(rng), cv::Scalar(uv(rng)), -1, cv::LINE_8);
    for (int k = 0; k < 5; ++k)
      cv::line(img, {ux(rng), uy(rng)}, {ux(rng), uy(rng)}, cv::Scalar(200), 1, cv::LINE_8);
    BlobDetectorOptions o;
    o.min_area = 0;
    o.min_roundness = 0;
    o.margin = 0;
    o.max_blobs = 100000;
    o.split_merged = false;
    BlobDetector det(o);
    std::vector<Observation> obs;
    det.Detect(img.data, img.cols, img.rows, static_cast<int>(img.step), &obs);
    cv::Mat bin, labels, stats, centroids;
    cv::threshold(img, bin, 40, 255, cv::THRESH_BINARY);
    const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8);
    ASSERT_EQ(static_cast<int>(obs.size()), n - 1) << trial;
    std::vector<int> ours, theirs;
    for (const auto& b : obs) ours.push_back(static_cast<int>(b.area));
    for (int i = 1; i < n; ++i) theirs.push_back(stats.at<int>(i, cv::CC_STAT_AREA));
    std::sort(ours.begin(), ours.end());
    std::sort(theirs.begin(), theirs.end());
    EXPECT_EQ(ours, theirs) << trial;
  }
}

TEST(BlobDetector, TouchingMarkersAreFlaggedMergedAndSplit) {
  const std::vector<Disc> pair = {{{200.3, 200.1}, 5}, {{209.6, 203.2}, 5}};
  const auto img = Render(pair, 0, 1);
  BlobDetectorOptions whole;
  whole.split_merged = false;
  BlobDetector det(whole);
  std::vector<Observation> obs;
  det.Detect(img.data(), kW, kH, kW, &obs);
  ASSERT_EQ(obs.size(), 1u);
  EXPECT_TRUE(obs[0].flags & Observation::kMerged);
  EXPECT_LT(obs[0].roundness, 0.7f);
  // Split, each half lands near one of the two markers.
  BlobDetector splitter;
  splitter.Detect(img.data(), kW, kH, kW, &obs);
  ASSERT_EQ(obs.size(), 2u);
  for (const Observation& o : obs) {
    EXPECT_TRUE(o.flags & Observation::kMerged);
    EXPECT_TRUE(o.flags & Observation::kSplit);
  }
  EXPECT_LT(CentroidRms(pair, obs), 0.3);
}

TEST(BlobDetector, FiltersAndMask) {
  std::vector<Disc> discs = {{{100, 100}, 3}, {{300, 200}, 3}, {{500, 300}, 12}};
  const auto img = Render(discs, 0, 2);
  BlobDetectorOptions o;
  o.max_area = 200;  // the big one (≈450 px) goes
  BlobDetector det(o);
  std::vector<Observation> obs;
  det.Detect(img.data(), kW, kH, kW, &obs);
  EXPECT_EQ(obs.size(), 2u);
  EXPECT_EQ(det.stats().rejected_area, 1);
  // Learn a mask from an "empty volume" frame that holds only the static reflection at (300, 200).
  const auto empty = Render({{{300, 200}, 3}}, 2, 3);
  std::vector<std::vector<Observation>> learned(1);
  det.Detect(empty.data(), kW, kH, kW, &learned[0]);
  BlobMask mask(kW, kH);
  mask.Learn(learned);
  det.Detect(img.data(), kW, kH, kW, &obs, &mask);
  ASSERT_EQ(obs.size(), 1u);
  EXPECT_NEAR(obs[0].x, 100, 0.05);
  EXPECT_EQ(det.stats().rejected_mask, 1);
  // Blob count bound keeps the largest.
  o.max_area = 5000;
  o.max_blobs = 1;
  BlobDetector one(o);
  one.Detect(img.data(), kW, kH, kW, &obs);
  ASSERT_EQ(obs.size(), 1u);
  EXPECT_NEAR(obs[0].x, 500, 0.05);
  EXPECT_EQ(one.stats().dropped_over_max, 2);
}

TEST(BlobDetector, BadFramesGiveDefinedResultsQuickly) {
  BlobDetector det;
  std::vector<Observation> obs;
  std::vector<uint8_t> img(size_t(kW) * kH, 0);
  det.Detect(img.data(), kW, kH, kW, &obs);  // empty
  EXPECT_TRUE(obs.empty());
  std::fill(img.begin(), img.end(), 255);  // saturated: one blob over everything, too big
  det.Detect(img.data(), kW, kH, kW, &obs);
  EXPECT_TRUE(obs.empty());
  EXPECT_EQ(det.stats().rejected_area, 1);
  std::mt19937 rng(1);  // noise over the whole frame: bounded work, defined result
  for (auto& p : img) p = static_cast<uint8_t>(rng());
  const auto t0 = std::chrono::steady_clock::now();
  det.Detect(img.data(), kW, kH, kW, &obs);
  EXPECT_TRUE(det.stats().run_limit_hit);
  EXPECT_LE(static_cast<int>(obs.size()), det.options().max_blobs);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  det.Detect(nullptr, 0, 0, 0, &obs);
  EXPECT_TRUE(obs.empty());
  EXPECT_EQ(BlobDetectorOptions{.threshold = 300}.Check(), "threshold must be in [0, 254]");
  EXPECT_EQ(BlobDetectorOptions().Check(), "");
}

TEST(BlobDetector, OddWidthsAndStrides) {
  for (int w : {1, 31, 63, 64, 65, 127, 130}) {
    const int stride = w + 3;
    std::vector<uint8_t> img(size_t(stride) * 9, 0);
    for (int x = 0; x < w; ++x) img[size_t(4) * stride + x] = 100;  // a full-width line
    img[size_t(4) * stride + w] = 255;                             // padding must be ignored
    BlobDetectorOptions o;
    o.min_area = 0;
    o.min_roundness = 0;
    o.split_merged = false;
    BlobDetector det(o);
    std::vector<Observation> obs;
    det.Detect(img.data(), w, 9, stride, &obs);
    ASSERT_EQ(obs.size(), 1u) << w;
    EXPECT_EQ(obs[0].area, w) << w;
  }
}

}  // namespace
}  // namespace yubi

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
    for (const Observation& o : obs)
      best = std::min(best, (Eigen::Vector2d(o.x, o.y) - d.uv).norm());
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
    std::printf("diameter %4.1f px: centroid RMS %.4f px noise-free, %.4f px with noise 2\n",
                diameter, std::sqrt(sq_off / n), std::sqrt(sq_noise / n));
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
    o.threshold_mode = ThresholdMode::kFixed;  // the same threshold as OpenCV's below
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
  // A fixed threshold: a frame of noise then holds far more light than markers (a following
  // threshold would rise above it, see TheThresholdFollowsTheBackground).
  BlobDetector det(BlobDetectorOptions{.threshold_mode = ThresholdMode::kFixed});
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
    img[size_t(4) * stride + w] = 255;                              // padding must be ignored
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

// Blobs like a real IR camera's (the renderer's real-blob look): a brighter background with its
// noise and a slope, markers that saturate, bloom and are not round, from 4-px dim spots to
// 80-px bright ones. The default options find each once (a single bloomed or oval blob is not
// split) and keep its centre; two bright ones whose halos join are split at their cores.
TEST(BlobDetector, RealLookingBlobsKeepTheirCentres) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> unit(0, 1);
  BlobDetector det;
  std::vector<Observation> obs;
  double sq = 0;
  int n = 0;
  for (int rep = 0; rep < 8; ++rep) {
    std::vector<uint8_t> img(size_t(kW) * kH);
    std::normal_distribution<double> noise(30, 3.7);
    for (auto& p : img) p = uint8_t(std::clamp(std::lround(noise(rng)), 0L, 255L));
    AddSlope(img.data(), kW, kH, kW, 0.02, 2 * M_PI * unit(rng));
    std::vector<Disc> discs = RandomDiscs(rng, 12, 8);
    for (size_t k = 0; k < discs.size(); ++k) {
      discs[k].radius = 1.2 + 4.0 * k / (discs.size() - 1);  // 4 px to 80 px
      BlobLook look;
      look.aspect = 1 + 0.3 * unit(rng);
      look.angle = M_PI * unit(rng);
      look.halo = 0.15;
      look.halo_sigma = 2.0;
      const double peak = k < 2 ? 90 : 450;  // dim ones, and ones the sensor cannot hold
      DrawMarkerBlob(img.data(), kW, kH, kW, discs[k].uv, discs[k].radius, peak, 0.6, look);
    }
    det.Detect(img.data(), kW, kH, kW, &obs);
    ASSERT_EQ(obs.size(), discs.size()) << "frame " << rep;
    for (const Observation& o : obs) EXPECT_EQ(o.flags & Observation::kSplit, 0);
    sq += std::pow(CentroidRms(discs, obs), 2) * discs.size();
    n += static_cast<int>(discs.size());
    EXPECT_NEAR(det.stats().background, 30, 1.0);
    // The slope (±6 grey levels over the image) widens the spread a little.
    EXPECT_GT(det.stats().noise, 3.2);
    EXPECT_LT(det.stats().noise, 5.5);
  }
  const double rms = std::sqrt(sq / n);
  std::printf("real-looking blobs: centroid RMS %.3f px over %d blobs\n", rms, n);
  EXPECT_LE(rms, 0.1);

  // Two saturated, blooming LEDs 9 px apart: their halos join them at the threshold.
  std::vector<uint8_t> img(size_t(kW) * kH, 30);
  const std::vector<Disc> pair = {{{300.3, 200.6}, 3}, {{309.1, 202.4}, 3}};
  BlobLook look;
  look.halo = 0.25;
  look.halo_sigma = 3;
  for (const Disc& d : pair) DrawMarkerBlob(img.data(), kW, kH, kW, d.uv, d.radius, 500, 0.6, look);
  det.Detect(img.data(), kW, kH, kW, &obs);
  ASSERT_EQ(obs.size(), 2u);
  for (const Observation& o : obs) EXPECT_TRUE(o.flags & Observation::kSplit);
  EXPECT_LT(CentroidRms(pair, obs), 0.15);
}

// The threshold follows the image: the same markers on a dark and on a bright, noisy background
// are found alike, with no threshold set; a fixed threshold stays available.
TEST(BlobDetector, TheThresholdFollowsTheBackground) {
  std::mt19937 rng(5);
  const auto discs = RandomDiscs(rng, 6, 6);
  for (const auto& [bg, sigma] : {std::pair{8.0, 2.0}, {30.0, 3.7}, {70.0, 6.0}}) {
    std::vector<uint8_t> img(size_t(kW) * kH);
    std::normal_distribution<double> noise(bg, sigma);
    for (auto& p : img) p = uint8_t(std::clamp(std::lround(noise(rng)), 0L, 255L));
    for (const Disc& d : discs) DrawMarkerDisc(img.data(), kW, kH, kW, d.uv, d.radius, 150, 0.6);
    BlobDetector det;
    std::vector<Observation> obs;
    det.Detect(img.data(), kW, kH, kW, &obs);
    EXPECT_EQ(obs.size(), discs.size()) << "background " << bg;
    EXPECT_NEAR(det.stats().threshold, bg + std::max(32.0, 8 * sigma), 2.5) << "background " << bg;
    EXPECT_LT(CentroidRms(discs, obs), 0.1) << "background " << bg;
    // A fixed threshold of 40 sits in the bright backgrounds' noise: it keeps its value and
    // scans thousands of runs of noise (the contrast test then turns most of them away).
    BlobDetector fixed(BlobDetectorOptions{.threshold_mode = ThresholdMode::kFixed});
    fixed.Detect(img.data(), kW, kH, kW, &obs);
    EXPECT_EQ(fixed.stats().threshold, 40);
    if (bg >= 30) {
      EXPECT_GT(fixed.stats().runs, 300) << "background " << bg;
    }
  }
}

// The simulator's real-blob look on the demo rig (saturated, blooming, oval markers on a sloped
// background): every marker a camera sees is found where it projects.
TEST(BlobDetector, SimulatedRealBlobsOnTheDemoRig) {
  SimOptions o;
  o.motion.kind = MotionKind::kGrasp;
  o.render.real.on = true;
  o.render.background = 30;
  o.render.noise_sigma = 3.7;
  const SyntheticWorld world(Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml"), o,
                             120);
  BlobDetector det;
  std::vector<Observation> obs;
  std::vector<uint8_t> img(1280 * 1024);
  double sq = 0;
  int n = 0, saturated = 0;
  for (int f = 0; f < 60; f += 6) {
    const FrameTruth truth = world.Truth(f);
    for (int cam = 0; cam < 6; cam += 2) {
      world.Render(cam, truth, img.data(), 1280);
      det.Detect(img.data(), 1280, 1024, 1280, &obs);
      for (const MarkerView& v : truth.views[cam]) {
        if (!v.visible) continue;
        double best = 1e9;
        for (const Observation& b : obs) {
          best = std::min(best, (Eigen::Vector2d(b.x, b.y) - v.uv).norm());
          saturated += (b.flags & Observation::kSaturated) != 0;
        }
        // Markers that overlap in the image are another test's business.
        bool apart = true;
        for (const MarkerView& w : truth.views[cam])
          apart = apart && (&w == &v || !w.visible || (w.uv - v.uv).norm() > 3 * v.radius_px + 4);
        if (!apart) continue;
        EXPECT_LT(best, 0.5) << "frame " << f << " camera " << cam;
        sq += best * best;
        ++n;
      }
    }
  }
  ASSERT_GT(n, 100);
  EXPECT_GT(saturated, 0);  // the look does saturate
  const double rms = std::sqrt(sq / n);
  std::printf("simulated real-looking markers on the demo rig: centroid RMS %.3f px over %d\n", rms,
              n);
  EXPECT_LE(rms, 0.1);
}

}  // namespace
}  // namespace yubi

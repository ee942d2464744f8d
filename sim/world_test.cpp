#include "sim/world.h"

#include <gtest/gtest.h>

#include <cmath>

#include "util/error.h"

namespace yubi {
namespace {

Rig DemoRig() { return Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml"); }

SimOptions Quiet() {
  SimOptions o;
  o.render.noise_sigma = 0;
  return o;
}

// Background-subtracted, intensity-weighted centroid of the window around uv.
Eigen::Vector2d Centroid(const std::vector<uint8_t>& img, int w, const Eigen::Vector2d& uv,
                         int half, double background, double* mass = nullptr) {
  double sx = 0, sy = 0, s = 0;
  for (int y = static_cast<int>(uv.y()) - half; y <= static_cast<int>(uv.y()) + half; ++y)
    for (int x = static_cast<int>(uv.x()) - half; x <= static_cast<int>(uv.x()) + half; ++x) {
      const double v = img[static_cast<size_t>(y) * w + x] - background;
      sx += v * x;
      sy += v * y;
      s += v;
    }
  if (mass) *mass = s;
  return {sx / s, sy / s};
}

TEST(Render, OptionsAreCheckedAndTheBadFieldNamed) {
  EXPECT_EQ(RenderOptions().Check(), "");
  SimOptions o;
  o.render.real.max_aspect = 0.5;
  EXPECT_EQ(o.render.Check(), "real.max_aspect must be in [1, 3] (is 0.5)");
  o.render = {};
  o.render.blur_px = 0;
  try {
    SyntheticWorld world(DemoRig(), o, 120);
    ADD_FAILURE() << "a blur of 0 px was taken";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "synthetic render: blur_px must be in [0.05, 5] (is 0)");
  }
}

TEST(Render, MarkerCentroidIsItsProjectionAndItsSizeIsRight) {
  Rig rig = DemoRig();
  rig.cameras.resize(1);
  PinholeCamera& cam = rig.cameras[0];
  SyntheticWorld world(rig, Quiet(), 120);
  std::vector<uint8_t> img(static_cast<size_t>(cam.width) * cam.height);
  double worst = 0;
  // Markers from 4 to 30 px across at random sub-pixel positions over the image.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(100, cam.width - 100), uy(100, cam.height - 100);
  for (double diameter : {4.0, 6.0, 10.0, 18.0, 30.0}) {
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector2d uv(ux(rng), uy(rng));
      // The sphere whose projection is this size at this pixel.
      const Ray ray = cam.RayThrough(uv);
      const double depth_along = 0.5 * (cam.fx + cam.fy) * 2.5 / (diameter / 2);
      Scene scene;
      scene.markers.push_back({"J1", ray.origin + ray.direction * depth_along, 2.5});
      const FrameTruth t = world.TruthOf(0, scene);
      ASSERT_TRUE(t.views[0][0].visible);
      EXPECT_NEAR(2 * t.views[0][0].radius_px, diameter, 0.01 * diameter);
      EXPECT_LT((t.views[0][0].uv - uv).norm(), 1e-6);
      world.Render(0, t, img.data(), cam.width);
      double mass = 0;
      const Eigen::Vector2d c =
          Centroid(img, cam.width, uv, static_cast<int>(diameter) + 4, 8, &mass);
      worst = std::max(worst, (c - uv).norm());
      // The disc's light: a radial edge blurred by sigma integrates to pi (r^2 + sigma^2); the
      // dome adds a fifth of a hemisphere over the disc.
      const double r = t.views[0][0].radius_px, sigma = 0.6;
      const double expected_mass =
          220 * (0.8 * M_PI * (r * r + sigma * sigma) + 0.2 * M_PI * r * r * 2.0 / 3.0);
      EXPECT_NEAR(mass, expected_mass, 0.03 * expected_mass) << diameter;
    }
  }
  EXPECT_LT(worst, 0.05);
}

TEST(Render, MarkerBehindAFingerIsNotDrawnAndTruthSaysSo) {
  Rig rig = DemoRig();
  rig.cameras.resize(2);
  SyntheticWorld world(rig, Quiet(), 120);
  const PinholeCamera& cam = rig.cameras[0];
  const Eigen::Vector3d marker(0, 150, 0);
  const Eigen::Vector3d toward = (cam.Center() - marker).normalized();
  // A finger segment across the line of sight, 100 mm in front of the marker.
  const Eigen::Vector3d mid = marker + 100 * toward;
  const Eigen::Vector3d across = toward.cross(Eigen::Vector3d::UnitY()).normalized();
  Scene scene;
  scene.markers.push_back({"J3", marker, 2.5});
  scene.occluders.push_back({mid - 30 * across, mid + 30 * across, 8});
  const FrameTruth t = world.TruthOf(0, scene);
  EXPECT_FALSE(t.views[0][0].visible);
  EXPECT_TRUE(t.views[1][0].visible);  // the other camera looks past the finger
  EXPECT_EQ(t.VisibleCameras(0, rig), std::vector<std::string>{"cam1"});
  std::vector<uint8_t> img(static_cast<size_t>(cam.width) * cam.height);
  world.Render(0, t, img.data(), cam.width);
  const Eigen::Vector2d uv = t.views[0][0].uv;
  EXPECT_EQ(img[static_cast<size_t>(std::lround(uv.y())) * cam.width + std::lround(uv.x())], 8);
  world.Render(1, t, img.data(), cam.width);
  const Eigen::Vector2d uv1 = t.views[1][0].uv;
  EXPECT_GT(img[static_cast<size_t>(std::lround(uv1.y())) * cam.width + std::lround(uv1.x())], 150);
}

TEST(Render, HandMotionsHideSomeMarkersFromSomeCameras) {
  SimOptions o;
  o.motion.kind = MotionKind::kGrasp;
  SyntheticWorld world(DemoRig(), o, 120);
  int hidden = 0, seen = 0;
  for (int f = 0; f < 600; f += 5) {
    const FrameTruth t = world.Truth(f);
    for (const auto& cam : t.views)
      for (const auto& v : cam) (v.visible ? seen : hidden)++;
  }
  EXPECT_GT(hidden, 0);
  EXPECT_GT(seen, hidden);
}

// A subject wearing only some markers (the reduced set): the others are never seen, but their
// truth is there; a label that is no hand marker, or one given twice, is refused by name.
TEST(Render, MarkersNotWornAreNeverSeenButStayInTheTruth) {
  const SimOptions o = SimOptions::FromYaml(
      YamlNode::LoadString("motion: free\nmarkers_worn: [J1, J4, J5, J6, J9]\n", "sim.yaml"));
  ASSERT_EQ(o.markers_worn.size(), 5u);
  SyntheticWorld world(DemoRig(), o, 120);
  int worn_seen = 0;
  for (int f = 0; f < 240; f += 10) {
    const FrameTruth t = world.Truth(f);
    int hand = 0;
    for (size_t m = 0; m < t.scene.markers.size(); ++m) {
      const std::string& l = t.scene.markers[m].label;
      if (l[0] != 'J') continue;
      ++hand;
      const bool worn = l == "J1" || l == "J4" || l == "J5" || l == "J6" || l == "J9";
      if (worn) {
        worn_seen += t.VisibleCameras(m, world.rig()).size() >= 2;
      } else {
        EXPECT_TRUE(t.VisibleCameras(m, world.rig()).empty()) << l;
      }
    }
    EXPECT_EQ(hand, 9);
  }
  EXPECT_GT(worn_seen, 24 * 4);
  auto error = [](const std::string& yaml) {
    try {
      SimOptions::FromYaml(YamlNode::LoadString(yaml, "sim.yaml"));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("markers_worn: [J1, K2]\n").find("'K2' is not a hand marker"), std::string::npos);
  EXPECT_NE(error("markers_worn: [J1, J1]\n").find("listed twice"), std::string::npos);
  EXPECT_NE(error("markers_worn: []\n").find("list the markers worn"), std::string::npos);
}

TEST(Render, SameSeedSameImagesOtherSeedOthers) {
  SimOptions o;
  o.motion.kind = MotionKind::kFree;
  o.render.static_strays_per_camera = 2;
  o.motion.moving_strays = 1;
  o.render.drop_probability = 0.1;
  Rig rig = DemoRig();
  SyntheticWorld a(rig, o, 120), b(rig, o, 120);
  o.motion.seed = 2;
  SyntheticWorld c(rig, o, 120);
  const size_t n = 1280 * 1024;
  std::vector<uint8_t> ia(n), ib(n), ic(n);
  int drops = 0;
  for (int f = 0; f < 40; ++f) {
    const FrameTruth ta = a.Truth(f), tb = b.Truth(f), tc = c.Truth(f);
    ASSERT_EQ(ta.scene.markers.size(), 10u);  // nine markers and one stray
    EXPECT_EQ(ta.dropped, tb.dropped);
    for (int cam = 0; cam < 6; ++cam) drops += ta.dropped[cam];
    a.Render(3, ta, ia.data(), 1280);
    b.Render(3, tb, ib.data(), 1280);
    c.Render(3, tc, ic.data(), 1280);
    EXPECT_EQ(ia, ib);
    EXPECT_NE(ia, ic);
  }
  EXPECT_GT(drops, 5);
  EXPECT_LT(drops, 50);
}

TEST(Render, NoiseHasTheConfiguredLevel) {
  Rig rig = DemoRig();
  SimOptions o;  // default: background 8, sigma 2
  SyntheticWorld world(rig, o, 120);
  std::vector<uint8_t> img(1280 * 1024);
  Scene empty;
  world.Render(0, world.TruthOf(5, empty), img.data(), 1280);
  double s = 0, s2 = 0;
  for (uint8_t v : img) {
    s += v;
    s2 += double(v) * v;
  }
  const double mean = s / img.size(), sd = std::sqrt(s2 / img.size() - mean * mean);
  EXPECT_NEAR(mean, 8.0, 0.05);
  EXPECT_NEAR(sd, 2.0, 0.1);
}

TEST(SegmentDistance, KnownAnswers) {
  using V = Eigen::Vector3d;
  EXPECT_NEAR(SegmentSegmentDistance(V(0, 0, 0), V(1, 0, 0), V(0, 1, -1), V(0, 1, 1)), 1.0, 1e-12);
  EXPECT_NEAR(SegmentSegmentDistance(V(0, 0, 0), V(1, 0, 0), V(3, 0, 0), V(4, 0, 0)), 2.0, 1e-12);
  EXPECT_NEAR(SegmentSegmentDistance(V(0, 0, 0), V(0, 0, 0), V(-1, 2, 0), V(1, 2, 0)), 2.0, 1e-12);
}

}  // namespace
}  // namespace yubi

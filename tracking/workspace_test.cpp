#include "tracking/workspace.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "util/error.h"

namespace yubi {
namespace {

// Markers 0 (end), 1, 2, 3 (the frame: origin, axis, plane) of a rigid hand in a random pose, with
// the end on a circle of radius 50 mm in the frame's xy plane, at angle `a` (radians).
std::vector<Eigen::Vector3d> Pose(double a, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Quaterniond q = Eigen::Quaterniond(u(*rng), u(*rng), u(*rng), u(*rng)).normalized();
  const Eigen::Vector3d t(300 * u(*rng), 300 * u(*rng), 300 * u(*rng));
  auto world = [&](const Eigen::Vector3d& local) -> Eigen::Vector3d { return q * local + t; };
  return {world({50 * std::cos(a), 50 * std::sin(a), 0}), world({0, 0, 0}), world({70, 0, 0}),
          world({20, 40, 0})};
}

TEST(Workspace, LearntFromFramesInAnyPoseHoldsTheEndWhereItWent) {
  std::mt19937_64 rng(5);
  std::vector<std::vector<Eigen::Vector3d>> frames;
  for (int i = 0; i < 2000; ++i) frames.push_back(Pose(M_PI * i / 2000.0, &rng));  // a half circle
  frames.push_back({Eigen::Vector3d::Constant(NAN), frames[0][1], frames[0][2], frames[0][3]});
  const int frame[3] = {1, 2, 3};
  const MarkerSet::Workspace w = LearnWorkspace(frames, 0, frame, 3.0, 4.0);
  // One point per 3 mm cube the end passed through along a half circle of 157 mm.
  EXPECT_GT(w.points.size(), 40u);
  EXPECT_LT(w.points.size(), 160u);  // a curve crosses some cubes by a corner
  MarkerSet set;
  set.markers = {{"E", ""}, {"O", ""}, {"X", ""}, {"P", ""}};
  set.workspaces = {w};
  const Workspaces ws(set);
  ASSERT_EQ(ws.Of(0), 0);
  EXPECT_EQ(ws.Of(1), -1);
  for (double a : {0.3, 1.0, 2.5}) {
    const auto p = Pose(a, &rng);
    EXPECT_TRUE(ws.Inside(0, p[0], p[1], p[2], p[3])) << a;
    // The same end 10 mm further out, or on the half circle it never went to: outside.
    const Eigen::Vector3d out = p[1] + (p[0] - p[1]) * 1.2;
    EXPECT_FALSE(ws.Inside(0, out, p[1], p[2], p[3])) << a;
    EXPECT_TRUE(ws.Inside(0, out, p[1], p[2], p[3], 8.0)) << a;  // within a wider radius
    const auto other = Pose(-a, &rng);
    EXPECT_FALSE(ws.Inside(0, other[0], other[1], other[2], other[3])) << a;
  }
  // A frame with its three markers in a line says nothing.
  const auto p = Pose(1.0, &rng);
  EXPECT_FALSE(ws.Inside(0, p[0], p[1], p[2], p[1] + 2 * (p[2] - p[1])));
  // Too few frames with the end and its frame seen.
  frames.resize(50);
  EXPECT_THROW(LearnWorkspace(frames, 0, frame, 3.0, 4.0), InputError);
}

// The frame is the back of the hand, for the full set as for the reduced one; a free end never seen
// with it is named.
TEST(Workspace, LearntForEachFreeEndFromTheBackOfTheHand) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-100, 100);
  std::vector<MarkerFrame> capture(150);
  for (size_t f = 0; f < capture.size(); ++f) {
    capture[f].frame = static_cast<int64_t>(f);
    for (int j = 1; j <= 9; ++j) {
      MarkerPoint p;
      p.label = "J" + std::to_string(j);
      p.position = {u(rng), u(rng), u(rng)};
      capture[f].points.push_back(p);
    }
  }
  for (const char* file : {"markersets/two_finger.yaml", "markersets/reduced.yaml"}) {
    const MarkerSet set = MarkerSet::Load(std::string(YUBI_SOURCE_DIR) + "/configs/" + file);
    const MarkerSet out = WithLearntWorkspaces(set, capture);
    ASSERT_EQ(out.workspaces.size(), 2u) << file;
    for (const MarkerSet::Workspace& w : out.workspaces) {
      EXPECT_TRUE(out.label(w.marker) == "J1" || out.label(w.marker) == "J9") << file;
      EXPECT_EQ(out.label(w.frame[0]), "J4") << file;
      EXPECT_EQ(out.label(w.frame[1]), "J5") << file;
      EXPECT_EQ(out.label(w.frame[2]), "J6") << file;
      EXPECT_GT(w.points.size(), 100u) << file;  // random positions: one cube each
    }
  }
  for (MarkerFrame& f : capture) f.points.pop_back();  // J9 never seen
  try {
    WithLearntWorkspaces(
        MarkerSet::Load(std::string(YUBI_SOURCE_DIR) + "/configs/markersets/reduced.yaml"),
        capture);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("J9: workspace: only 0 frames"), std::string::npos)
        << e.what();
  }
}

TEST(Workspace, ASetWithoutThreeMarkersBesidesItsEndsHasNoFrame) {
  MarkerSet set;
  set.name = "pair";
  set.markers = {{"A", ""}, {"B", ""}, {"C", ""}};
  set.chains = {{"c", {0, 1, 2}}};
  set.segments = {{0, 1, 10, 9, 11, 0.5}, {1, 2, 10, 9, 11, 0.5}};
  try {
    WithLearntWorkspaces(set, {});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("three markers that are not free ends"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace yubi

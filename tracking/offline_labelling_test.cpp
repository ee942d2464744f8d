#include "tracking/offline_labelling.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "tracking/marker_files.h"
#include "tracking/marker_set_learn.h"
#include "util/error.h"
#include "util/testing/real_data.h"

namespace yubi {
namespace {

// A rigid body of four markers (A, B, C on a plate, D at a hinge) and a fingertip E on a 25 mm
// segment from D that flexes in [0, 60] degrees about the plate's Y axis; the whole moves and
// turns at random. Known answers: four rigid distances, one constant but bending segment, and the
// angle at D between E and any plate marker.
struct Hinge {
  std::vector<Eigen::Vector3d> body = {{0, 0, 0}, {40, 0, 0}, {0, 30, 0}, {70, 10, 0}};
  double tip_mm = 25;
  Eigen::Vector3d Tip(double theta) const {
    return body[3] + tip_mm * Eigen::Vector3d(std::cos(theta), 0, std::sin(theta));
  }
};

// Frames first .. first + frames - 1 of the motion.
std::vector<MarkerFrame> HingeCapture(int first, int frames, double noise_mm, uint64_t seed,
                                      std::vector<double>* thetas = nullptr) {
  const Hinge h;
  const char* labels[] = {"A", "B", "C", "D", "E"};
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, noise_mm);
  std::vector<MarkerFrame> out(frames);
  for (int i = 0; i < frames; ++i) {
    const int f = first + i;
    const double theta = (30 + 30 * std::sin(f * 0.05)) * M_PI / 180;
    if (thetas) thetas->push_back(theta);
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(1, 0.3 * std::sin(f * 0.01), 0.2 * std::cos(f * 0.013),
                           0.1 * std::sin(f * 0.007))
            .normalized();
    const Eigen::Vector3d t(100 * std::sin(f * 0.003), 200 + 50 * std::cos(f * 0.002),
                            10 * std::sin(f * 0.004));
    std::vector<Eigen::Vector3d> local = h.body;
    local.push_back(h.Tip(theta));
    out[i].frame = f;
    out[i].timestamp_ns = f * 10'000'000LL;
    for (size_t m = 0; m < local.size(); ++m) {
      MarkerPoint p;
      p.label = labels[m];
      p.position = q * local[m] + t + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      out[i].points.push_back(p);
    }
  }
  return out;
}

TEST(LearnMarkerSet, RigidBodyAndAHinge) {
  std::vector<double> thetas;
  const auto frames = HingeCapture(0, 1500, 0.02, 3, &thetas);
  MarkerSetLearnReport report;
  MarkerSetLearnOptions o;
  o.name = "hinge";
  const MarkerSet s = LearnMarkerSet(frames, {"A", "B", "C", "D", "E"}, o, &report);
  std::printf("%s%s", report.ToText().c_str(), s.ToYamlString().c_str());
  ASSERT_EQ(s.size(), 5);
  EXPECT_EQ(s.name, "hinge");
  const Hinge h;
  // Every distance of the plate is rigid: four on the tree, the other two links.
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) {
      const int g = s.FindSegment(a, b);
      ASSERT_GE(g, 0) << s.label(a) << "-" << s.label(b);
      const double truth = (h.body[a] - h.body[b]).norm();
      EXPECT_NEAR(s.segments[g].nominal_mm, truth, 0.05);
      EXPECT_NEAR(s.segments[g].min_mm, truth - 2, 0.1);
      EXPECT_NEAR(s.segments[g].max_mm, truth + 2, 0.1);
      EXPECT_DOUBLE_EQ(s.segments[g].sd_mm, 0.3);  // the floor
    }
  // The tip hangs on D alone: its distances to the plate change as it bends.
  const int de = s.FindSegment(3, 4);
  ASSERT_GE(de, 0);
  EXPECT_NEAR(s.segments[de].nominal_mm, h.tip_mm, 0.05);
  for (int a = 0; a < 3; ++a) EXPECT_LT(s.FindSegment(a, 4), 0) << s.label(a);
  EXPECT_EQ(s.segments.size(), 7u);
  // E ends a chain; the chains cover the tree.
  bool ends = false;
  for (const MarkerSet::Chain& c : s.chains) ends = ends || c.markers.front() == 4;
  EXPECT_TRUE(ends);
  // The angle at D between E and each of D's plate neighbours: the range the hinge swept, widened
  // by 10 degrees.
  int at_d = 0;
  for (const MarkerSet::Angle& an : s.angles) {
    if (an.at != 3 || (an.a != 4 && an.b != 4)) continue;
    const int other = an.a == 4 ? an.b : an.a;
    double lo = 180, hi = 0;
    for (double th : thetas) {
      const Eigen::Vector3d u = h.Tip(th) - h.body[3], v = h.body[other] - h.body[3];
      const double deg = std::acos(u.dot(v) / (u.norm() * v.norm())) * 180 / M_PI;
      lo = std::min(lo, deg);
      hi = std::max(hi, deg);
    }
    EXPECT_NEAR(an.min_deg, std::max(0.0, lo - 10), 0.5) << s.label(other);
    EXPECT_NEAR(an.max_deg, std::min(180.0, hi + 10), 0.5) << s.label(other);
    ++at_d;
  }
  EXPECT_GE(at_d, 1);
  // What it writes, it reads.
  std::string error;
  EXPECT_TRUE(s.IsValid(&error)) << error;
  const MarkerSet back = MarkerSet::FromYaml(YamlNode::LoadString(s.ToYamlString(), "learnt.yaml"));
  EXPECT_EQ(back.segments.size(), s.segments.size());
  EXPECT_EQ(back.angles.size(), s.angles.size());
}

TEST(LearnMarkerSet, LabelsWhatItLearnt) {
  const auto train = HingeCapture(0, 1500, 0.05, 5);
  const MarkerSet s = LearnMarkerSet(train, {"A", "B", "C", "D", "E"});
  // Later frames of the same motion, relabelled: the input's labels are the answer.
  auto test = HingeCapture(1500, 600, 0.05, 6);
  std::mt19937_64 rng(9);
  for (MarkerFrame& f : test) std::shuffle(f.points.begin(), f.points.end(), rng);
  OfflineLabellingReport r;
  const auto out = LabelCapture(test, s, {}, &r);
  std::printf("%s", r.ToText().c_str());
  ASSERT_TRUE(r.compared);
  EXPECT_EQ(out.size(), test.size());
  EXPECT_GE(r.accuracy(), 0.995);
  EXPECT_EQ(r.longest_wrong_run(), 0);
  EXPECT_EQ(r.others_labelled, 0);
  for (const auto& m : r.markers) EXPECT_EQ(m.present, 600);

  // The same points unlabelled: the same labels come out (the input's are never looked at), and
  // the report says per marker what was labelled.
  auto bare = test;
  for (MarkerFrame& f : bare)
    for (MarkerPoint& p : f.points) p.label = "unlabeled";
  OfflineLabellingReport rb;
  const auto out_bare = LabelCapture(bare, s, {}, &rb);
  EXPECT_FALSE(rb.compared);
  ASSERT_EQ(out_bare.size(), out.size());
  for (size_t f = 0; f < out.size(); ++f) {
    ASSERT_EQ(out_bare[f].points.size(), out[f].points.size());
    for (size_t i = 0; i < out[f].points.size(); ++i)
      EXPECT_EQ(out_bare[f].points[i].label, out[f].points[i].label) << f << " " << i;
  }
  EXPECT_EQ(rb.points_unlabelled, r.points_unlabelled);
  for (size_t m = 0; m < rb.markers.size(); ++m) {
    EXPECT_EQ(rb.markers[m].labelled, r.markers[m].right + r.markers[m].given_elsewhere);
    EXPECT_EQ(rb.markers[m].present, 0);
  }
  EXPECT_NE(rb.ToText().find("labelled frames"), std::string::npos);
}

TEST(LearnMarkerSet, BadInput) {
  const auto frames = HingeCapture(0, 100, 0.05, 1);
  auto message = [&](const std::vector<std::string>& labels) {
    try {
      LearnMarkerSet(frames, labels);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({"A", "B", "Z"}).find("'Z' is never measured"), std::string::npos);
  EXPECT_NE(message({"A", "A"}).find("'A' is asked for twice"), std::string::npos);
  EXPECT_NE(message({"A"}).find("at least two labels"), std::string::npos);
  EXPECT_NE(message({"A", "bad label"}).find("not usable"), std::string::npos);
  // E is measured, but never with the others in enough frames.
  auto split = frames;
  for (size_t f = 0; f < split.size(); ++f)
    std::erase_if(split[f].points,
                  [&](const MarkerPoint& p) { return (p.label == "E") != (f < 10); });
  try {
    LearnMarkerSet(split, {"A", "B", "C", "D", "E"});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("markers E are never measured"), std::string::npos)
        << e.what();
  }
}

// The acceptance: a real Qualisys glove capture (100 Hz). A set for its 13 hand markers
// learnt on frames 1-2000; frames 2001-3000 given as unlabelled, shuffled points with 0.3 mm noise
// and 2 random ghost points per frame.
TEST(OfflineLabelling, RealGloveCapture) {
  YUBI_REQUIRE_REAL_DATA(path, "qualisys_glove/recording_part1.tsv");
  const MarkerRecording rec = ReadMarkerRecording(path);
  ASSERT_EQ(rec.frames.size(), 3000u);
  const std::vector<std::string> hand = {
      "hand_top",   "hand_left",     "hand_right",  "thumb_tip",   "thumb_middle",
      "little_tip", "little_middle", "ring_tip",    "ring_middle", "middle_middle",
      "middle_tip", "index_tip",     "index_middle"};
  const std::vector<MarkerFrame> train(rec.frames.begin(), rec.frames.begin() + 2000);
  MarkerSetLearnReport lr;
  MarkerSetLearnOptions lo;
  lo.name = "qualisys_glove";
  const MarkerSet set = LearnMarkerSet(train, hand, lo, &lr);
  std::printf("%s", lr.ToText().c_str());

  std::mt19937_64 rng(15);
  std::normal_distribution<double> noise(0, 0.3);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<MarkerFrame> test(rec.frames.begin() + 2000, rec.frames.end());
  for (MarkerFrame& f : test) {
    std::vector<MarkerPoint> pts;
    Eigen::Vector3d lo3 = Eigen::Vector3d::Constant(1e9), hi3 = -lo3;
    for (const MarkerPoint& p : f.points) {
      if (std::find(hand.begin(), hand.end(), p.label) == hand.end() || p.filled) continue;
      MarkerPoint q = p;  // keeps its label: the answer, which LabelCapture does not look at
      q.position += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      lo3 = lo3.cwiseMin(p.position);
      hi3 = hi3.cwiseMax(p.position);
      pts.push_back(q);
    }
    for (int i = 0; i < 2 && !pts.empty(); ++i) {
      MarkerPoint g;
      g.label = "unlabeled";
      for (int a = 0; a < 3; ++a) g.position[a] = lo3[a] - 30 + u01(rng) * (hi3[a] - lo3[a] + 60);
      pts.push_back(g);
    }
    std::shuffle(pts.begin(), pts.end(), rng);
    f.points = std::move(pts);
  }
  OfflineLabellingReport r;
  LabelCapture(test, set, {}, &r);
  std::printf("%s", r.ToText().c_str());
  ASSERT_TRUE(r.compared);
  EXPECT_GE(r.accuracy(), 0.995);
  EXPECT_LE(r.longest_wrong_run(), 2);
  EXPECT_LE(r.recovery_max(), 3);
  int64_t gaps = 0;
  for (const auto& m : r.markers) gaps += m.reappearances;
  EXPECT_GT(gaps, 13);  // real gaps were there to recover from
  // Forwards only (as the live service labels): the backward pass only adds labels, and here
  // every one it adds is right.
  OfflineLabellingOptions forward;
  forward.both_ways = false;
  OfflineLabellingReport f;
  LabelCapture(test, set, forward, &f);
  std::printf("forwards only: %s", f.ToText().c_str());
  EXPECT_EQ(f.named_backwards, 0);
  EXPECT_GT(r.named_backwards, 0);
  int64_t right_both = 0, right_fwd = 0, wrong_both = 0, wrong_fwd = 0;
  for (size_t m = 0; m < r.markers.size(); ++m) {
    right_both += r.markers[m].right;
    right_fwd += f.markers[m].right;
    wrong_both += r.markers[m].wrong + r.markers[m].given_elsewhere;
    wrong_fwd += f.markers[m].wrong + f.markers[m].given_elsewhere;
  }
  EXPECT_EQ(right_both, right_fwd + r.named_backwards);
  EXPECT_EQ(wrong_both, wrong_fwd);
  EXPECT_GE(f.accuracy(), 0.995);
}

}  // namespace
}  // namespace yubi

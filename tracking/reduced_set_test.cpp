// The reduced marker set (configs/markersets/reduced.yaml: the fingertips J1, J9 and the back of
// the hand J4, J5, J6) labelled on its own, with stray reflections, and with the finger joint
// markers it does not have also in view: those are points of no label, as a stray is. The
// subject's own reduced set (configs/subjects/default.reduced.yaml) adds where its fingertips can
// be, learnt from a range-of-motion capture of other seeds (101-103) than the ones labelled here.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <random>

#include "sim/world.h"
#include "tracking/evaluation.h"
#include "tracking/labeler.h"

namespace yubi {
namespace {

constexpr double kFps = 120;
const std::vector<std::string> kWorn = {"J1", "J4", "J5", "J6", "J9"};

bool IsWorn(const std::string& label) {
  return std::find(kWorn.begin(), kWorn.end(), label) != kWorn.end();
}

struct Sequence {
  std::vector<std::vector<Point3D>> points;
  std::vector<std::vector<TruthRow>> truth;
};

// Points as reconstruction gives them, from the synthetic world's truth: each marker seen by two or
// more cameras at its true position plus 0.05 mm noise, the moving stray object, and in 3 % of the
// frames one or two reflections anywhere near the hand for one frame; shuffled. `others_seen`: the
// finger joint markers J2, J3, J7, J8 are in view too (truth names them as strays, S-J2…, that no
// label may take), else they are not worn.
Sequence MakeSequence(MotionKind motion, uint64_t seed, int frames, bool others_seen) {
  const Rig rig = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml");
  SimOptions o;
  o.motion.kind = motion;
  o.motion.seed = seed;
  o.motion.moving_strays = 1;
  const SyntheticWorld world(rig, o, kFps);
  std::mt19937_64 rng(seed * 7919 + 17);
  std::normal_distribution<double> noise(0, 0.05);
  std::uniform_real_distribution<double> u01(0, 1);
  Sequence s;
  s.points.resize(frames);
  s.truth.resize(frames);
  for (int f = 0; f < frames; ++f) {
    const FrameTruth t = world.Truth(f);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (size_t m = 0; m < t.scene.markers.size(); ++m) {
      const SceneMarker& mk = t.scene.markers[m];
      const bool hand = mk.label[0] == 'J';
      if (hand && !IsWorn(mk.label) && !others_seen) continue;
      TruthRow row{f, t.timestamp_ns, mk.label, mk.position, t.VisibleCameras(m, rig)};
      if (hand && !IsWorn(mk.label)) row.label = "S-" + mk.label;
      if (hand) {
        lo = lo.cwiseMin(mk.position);
        hi = hi.cwiseMax(mk.position);
      }
      if (row.visible_cameras.size() >= 2) {
        Point3D p;
        p.position = mk.position + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        for (size_t c = 0; c < row.visible_cameras.size(); ++c)
          p.views.push_back({static_cast<int>(c), 0});
        s.points[f].push_back(p);
      }
      s.truth[f].push_back(std::move(row));
    }
    if (u01(rng) < 0.03) {
      const int n = u01(rng) < 0.5 ? 1 : 2;
      for (int i = 0; i < n; ++i) {
        Eigen::Vector3d p;
        for (int a = 0; a < 3; ++a) p[a] = lo[a] - 30 + u01(rng) * (hi[a] - lo[a] + 60);
        Point3D q;
        q.position = p;
        q.views = {{0, 0}, {1, 0}};
        s.points[f].push_back(q);
        s.truth[f].push_back({f, t.timestamp_ns, "S9" + std::to_string(i), p, {"cam0", "cam1"}});
      }
    }
    std::shuffle(s.points[f].begin(), s.points[f].end(), rng);
  }
  return s;
}

MarkerEvaluation Track(const Sequence& s, const MarkerSet& set, int* tip_swaps) {
  MarkerTracker tracker(set);
  LabelledFrame out;
  std::vector<std::vector<TrackedPoint>> tracked(s.points.size());
  const int j1 = set.Find("J1"), j9 = set.Find("J9");
  *tip_swaps = 0;
  std::map<std::string, int> given;  // "label on truth" counts of wrong labels, for the log
  for (size_t f = 0; f < s.points.size(); ++f) {
    tracker.Update(static_cast<int64_t>(f), s.points[f], &out);
    tracked[f] = ToTrackedPoints(out, s.points[f], set);
    for (int l = 0; l < set.size(); ++l) {
      const LabelledMarker& m = out.markers[static_cast<size_t>(l)];
      if (m.state != MarkerState::kMeasured) continue;
      for (const TruthRow& t : s.truth[f])
        if ((t.position - m.position).norm() < 1.0 && t.label != set.label(l))
          ++given[set.label(l) + " on " + t.label];
    }
    // A fingertip's label on the other fingertip.
    for (int l : {j1, j9}) {
      const LabelledMarker& m = out.markers[static_cast<size_t>(l)];
      if (m.state != MarkerState::kMeasured) continue;
      const std::string other = set.label(l == j1 ? j9 : j1);
      for (const TruthRow& t : s.truth[f])
        if (t.label == other && (t.position - m.position).norm() < 1.0) ++*tip_swaps;
    }
  }
  for (const auto& [what, n] : given) std::printf("  %s: %d frames\n", what.c_str(), n);
  return EvaluateMarkers(tracked, s.truth);
}

void Report(const char* what, MotionKind motion, uint64_t seed, const MarkerEvaluation& e,
            int tip_swaps) {
  std::printf(
      "reduced %-15s seed %llu %-22s accuracy %.4f %%  wrong %lld  unlabelled %lld  "
      "longest wrong %lld  strays labelled %lld  tip swaps %d\n",
      MotionName(motion).c_str(), static_cast<unsigned long long>(seed), what,
      100 * e.label_accuracy(), static_cast<long long>(e.labelled_wrong),
      static_cast<long long>(e.unlabelled), static_cast<long long>(e.longest_wrong_run),
      static_cast<long long>(e.strays_labelled), tip_swaps);
}

MarkerSet Reduced() {
  return MarkerSet::Load(std::string(YUBI_SOURCE_DIR) + "/configs/markersets/reduced.yaml");
}

MarkerSet SubjectReduced() {
  return MarkerSet::Load(std::string(YUBI_SOURCE_DIR) + "/configs/subjects/default.reduced.yaml");
}

struct Case {
  MotionKind motion;
  uint64_t seed;
};

class ReducedSet : public ::testing::TestWithParam<Case> {};

// 60 s at 120 Hz of each motion with the five markers worn, a moving stray and one-frame
// reflections: the fingertips never swap and no wrong label lasts more than two frames. With the
// nominal set, labels the lengths cannot settle are left out (in free motion the index tip for
// seconds at a time: its lengths to the hand change as fast as a stray's); the subject's
// workspaces settle them, and no stray takes a label.
TEST_P(ReducedSet, LabelsTheFiveMarkersWorn) {
  const Case c = GetParam();
  const Sequence s = MakeSequence(c.motion, c.seed, 60 * 120, /*others_seen=*/false);
  int tip_swaps = 0;
  const MarkerEvaluation e = Track(s, Reduced(), &tip_swaps);
  Report("(nominal)", c.motion, c.seed, e, tip_swaps);
  EXPECT_GE(e.label_accuracy(), 0.9);
  EXPECT_LE(e.longest_wrong_run, 2);
  EXPECT_EQ(tip_swaps, 0);
  EXPECT_GT(e.strays_reconstructed, 0);
  const MarkerEvaluation w = Track(s, SubjectReduced(), &tip_swaps);
  Report("(subject's)", c.motion, c.seed, w, tip_swaps);
  EXPECT_GE(w.label_accuracy(), c.motion == MotionKind::kFree ? 0.998 : 0.999);
  EXPECT_EQ(w.labelled_wrong, 0);
  EXPECT_EQ(w.strays_labelled, 0);
  EXPECT_EQ(tip_swaps, 0);
}

std::vector<Case> Cases() {
  std::vector<Case> out;
  for (MotionKind m : {MotionKind::kGrasp, MotionKind::kIndexRotation, MotionKind::kFree})
    for (uint64_t seed : {1, 2, 3}) out.push_back({m, seed});
  return out;
}

INSTANTIATE_TEST_SUITE_P(MotionsAndSeeds, ReducedSet, ::testing::ValuesIn(Cases()),
                         [](const auto& info) {
                           std::string n = MotionName(info.param.motion);
                           n.erase(std::remove(n.begin(), n.end(), '-'), n.end());
                           return n + "_seed" + std::to_string(info.param.seed);
                         });

// All nine markers in view of a session with the reduced set (the index circling): the joint
// markers J2, J3, J7, J8 sit along the fingers where a fingertip's lengths fit them too. Without
// the end clearance no first labelling is ever certain and nothing is labelled; with it the
// fingertips are the ends of rows of points, and the five are labelled, the four others not.
TEST(ReducedSet, TheFingerJointsMarkersDoNotHideTheFingertips) {
  const Sequence s = MakeSequence(MotionKind::kIndexRotation, 3, 20 * 120, /*others_seen=*/true);
  MarkerSet without = Reduced();
  ASSERT_GT(without.end_clearance_mm, 0);
  without.end_clearance_mm = 0;
  int swaps = 0;
  const MarkerEvaluation off = Track(s, without, &swaps);
  Report("(all nine, no clearance)", MotionKind::kIndexRotation, 3, off, swaps);
  EXPECT_LT(off.label_accuracy(), 0.01);
  const MarkerEvaluation on = Track(s, Reduced(), &swaps);
  Report("(all nine in view)", MotionKind::kIndexRotation, 3, on, swaps);
  EXPECT_GE(on.label_accuracy(), 0.999);
  EXPECT_EQ(on.labelled_wrong, 0);
  EXPECT_EQ(on.strays_labelled, 0);
  EXPECT_EQ(swaps, 0);
  // The subject's workspaces take in the finger joints' markers too (a joint sits where the tip
  // is when the finger flexes further): the end clearance still keeps them off the fingertips.
  const MarkerEvaluation subject = Track(s, SubjectReduced(), &swaps);
  Report("(all nine, subject's)", MotionKind::kIndexRotation, 3, subject, swaps);
  EXPECT_GE(subject.label_accuracy(), 0.99);
  EXPECT_EQ(subject.labelled_wrong, 0);
  EXPECT_EQ(subject.strays_labelled, 0);
  EXPECT_EQ(swaps, 0);
}

// Free motion, seed 3, starts with the index tip hidden for 43 frames and the thumb tip where
// either tip could be (inside both workspaces). The back of the hand is certain from the first
// frame and is named at once (the first labelling keeps each fingertip to its workspace of a
// whole frame, so no rival can dispute a frame marker by leaving it out); the thumb tip waits
// until the index tip settles which is which, and no label is wrong meanwhile.
TEST(ReducedSet, TheBackOfTheHandIsNamedWhileAFingertipIsInDoubt) {
  const Sequence s = MakeSequence(MotionKind::kFree, 3, 60, /*others_seen=*/false);
  const MarkerSet set = SubjectReduced();
  MarkerTracker tracker(set);
  LabelledFrame out;
  int hidden_tip_frames = 0;
  for (size_t f = 0; f < s.points.size(); ++f) {
    tracker.Update(static_cast<int64_t>(f), s.points[f], &out);
    bool j1_seen = false;
    for (const TruthRow& t : s.truth[f])
      if (t.label == "J1" && t.visible_cameras.size() >= 2) j1_seen = true;
    for (int l = 0; l < set.size(); ++l) {
      const LabelledMarker& m = out.markers[static_cast<size_t>(l)];
      if (m.state != MarkerState::kMeasured) continue;
      for (const TruthRow& t : s.truth[f]) {
        if ((t.position - m.position).norm() < 1.0) {
          EXPECT_EQ(t.label, set.label(l)) << "frame " << f;
        }
      }
    }
    if (j1_seen || f == 0) continue;  // frame 0: the first labelling is confirmed by frame 1
    ++hidden_tip_frames;
    for (const char* label : {"J4", "J5", "J6"})
      EXPECT_EQ(out.markers[static_cast<size_t>(set.Find(label))].state, MarkerState::kMeasured)
          << label << " frame " << f;
  }
  EXPECT_GE(hidden_tip_frames, 40);  // the case this test is about
}

}  // namespace
}  // namespace yubi

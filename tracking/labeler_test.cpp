#include "tracking/labeler.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>

#include "sim/world.h"
#include "tracking/blob_detector.h"
#include "tracking/evaluation.h"
#include "tracking/reconstruction.h"
#include "tracking/subject_calibration.h"
#include "util/error.h"

namespace yubi {
namespace {

constexpr double kFps = 120;

Rig DemoRig() { return Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml"); }
MarkerSet TwoFinger() {
  return MarkerSet::Load(std::string(YUBI_SOURCE_DIR) + "/configs/markersets/two_finger.yaml");
}
HandParams Subject(const std::string& name) {
  return HandParams::FromYaml(
      YamlNode::LoadFile(std::string(YUBI_SOURCE_DIR) + "/configs/subjects/" + name + ".yaml"));
}

// Per-frame points as reconstruction would give them, built from the synthetic world's ground
// truth: every marker seen by two or more cameras at its true position plus 0.05 mm Gaussian noise,
// the moving stray objects (S*) likewise, and now and then (stray_rate of the frames) one or two
// random reflections near the hand (S90, S91, one frame each); point order shuffled every frame.
struct Sequence {
  std::vector<std::vector<Point3D>> points;
  std::vector<std::vector<TruthRow>> truth;
};

struct SequenceOptions {
  MotionKind motion = MotionKind::kFree;
  std::string subject = "default";
  int frames = 60 * 120;
  uint64_t seed = 1;
  double stray_rate = 0.03;
  double noise_mm = 0.05;
};

Sequence MakeSequence(const Rig& rig, const SequenceOptions& so) {
  SimOptions o;
  o.motion.kind = so.motion;
  o.motion.seed = so.seed;
  o.motion.moving_strays = 1;
  o.motion.hand = Subject(so.subject);
  o.render.occlusion = true;
  const SyntheticWorld world(rig, o, kFps);
  std::mt19937_64 rng(so.seed * 7919 + 13);
  std::normal_distribution<double> noise(0, so.noise_mm);
  std::uniform_real_distribution<double> u01(0, 1);
  Sequence s;
  s.points.resize(so.frames);
  s.truth.resize(so.frames);
  for (int f = 0; f < so.frames; ++f) {
    const FrameTruth t = world.Truth(f);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (size_t m = 0; m < t.scene.markers.size(); ++m) {
      const SceneMarker& mk = t.scene.markers[m];
      TruthRow row{f, t.timestamp_ns, mk.label, mk.position, t.VisibleCameras(m, rig)};
      if (mk.label[0] == 'J') {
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
    if (u01(rng) < so.stray_rate) {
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

MarkerEvaluation Track(const Sequence& s, const MarkerSet& set,
                       const MarkerTrackerOptions& options = {},
                       MarkerTracker::Stats* stats = nullptr) {
  MarkerTracker tracker(set, options);
  LabelledFrame out;
  std::vector<std::vector<TrackedPoint>> tracked(s.points.size());
  for (size_t f = 0; f < s.points.size(); ++f) {
    tracker.Update(static_cast<int64_t>(f), s.points[f], &out);
    tracked[f] = ToTrackedPoints(out, s.points[f], set);
  }
  if (stats) *stats = tracker.stats();
  return EvaluateMarkers(tracked, s.truth);
}

void Report(const std::string& name, const MarkerEvaluation& e) {
  std::printf(
      "%-28s accuracy %.4f %%  wrong %lld  unlabelled %lld  swaps %lld  longest wrong %lld"
      "  recovery max %.0f (%zu)  strays labelled %lld\n",
      name.c_str(), 100 * e.label_accuracy(), static_cast<long long>(e.labelled_wrong),
      static_cast<long long>(e.unlabelled), static_cast<long long>(e.swaps),
      static_cast<long long>(e.longest_wrong_run), e.recovery_max, e.recovery_frames.size(),
      static_cast<long long>(e.strays_labelled));
}

// The issue's acceptance figures.
void ExpectGoodLabels(const MarkerEvaluation& e) {
  EXPECT_TRUE(e.has_labels);
  EXPECT_GE(e.label_accuracy(), 0.999);
  EXPECT_LE(e.longest_wrong_run, 2);
  EXPECT_LE(e.recovery_max, 5);
  EXPECT_EQ(e.strays_labelled, 0);
  EXPECT_GT(e.strays_reconstructed, 0);  // the strays were there to be mistaken
}

// The truth row of `label` in one frame's rows.
template <class Rows>
auto& RowOf(Rows& rows, const std::string& label) {
  for (auto& t : rows)
    if (t.label == label) return t;
  throw std::runtime_error("no " + label);
}

// Counts labels on points that are not their marker.
int WrongLabels(const LabelledFrame& out, const std::vector<Point3D>& pts,
                const std::vector<TruthRow>& truth, const MarkerSet& set) {
  int wrong = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (out.point_labels[i] < 0) continue;
    bool right = false;
    for (const TruthRow& t : truth)
      if (t.label == set.label(out.point_labels[i]) && (pts[i].position - t.position).norm() < 1)
        right = true;
    wrong += !right;
  }
  return wrong;
}

class MotionTest : public ::testing::TestWithParam<MotionKind> {};

// 60 s at 120 Hz of each motion, default subject, nominal marker set.
TEST_P(MotionTest, LabelsTheDefaultSubject) {
  const Rig rig = DemoRig();
  SequenceOptions so;
  so.motion = GetParam();
  const Sequence s = MakeSequence(rig, so);
  MarkerTracker::Stats stats;
  const MarkerEvaluation e = Track(s, TwoFinger(), {}, &stats);
  Report("default " + MotionName(GetParam()), e);
  ExpectGoodLabels(e);
  EXPECT_EQ(stats.initialisations, 1);
  EXPECT_EQ(stats.exhausted_searches, 0);
}

// The whole pipeline: rendered images of the demo rig (default noise, occlusion, two static
// reflections per camera and a moving stray), detection, reconstruction, then labelling. 20 s of
// each motion by default; YUBI_PIPELINE_FRAMES=7200 gives 60 s of motion, YUBI_PIPELINE_SEED=N
// the motion of seed N (1 by default).
TEST_P(MotionTest, LabelsThroughTheWholePipeline) {
  const char* env = std::getenv("YUBI_PIPELINE_FRAMES");
  const int frames = env ? std::atoi(env) : 2400;
  const char* seed_env = std::getenv("YUBI_PIPELINE_SEED");
  const Rig rig = DemoRig();
  SimOptions o;
  o.motion.kind = GetParam();
  o.motion.seed = seed_env ? std::strtoull(seed_env, nullptr, 10) : 1;
  o.motion.moving_strays = 1;
  o.render.static_strays_per_camera = 2;
  const SyntheticWorld world(rig, o, kFps);
  BlobDetector det;
  Reconstructor rec(rig);
  const MarkerSet set = TwoFinger();
  MarkerTracker tracker(set);
  std::vector<uint8_t> img(1280 * 1024);
  std::vector<std::vector<Observation>> obs(6);
  std::vector<const std::vector<Observation>*> ptrs;
  for (auto& ob : obs) ptrs.push_back(&ob);
  std::vector<Point3D> points;
  LabelledFrame out;
  std::vector<std::vector<TrackedPoint>> tracked(frames);
  std::vector<std::vector<TruthRow>> truth(frames);
  for (int f = 0; f < frames; ++f) {
    const FrameTruth t = world.Truth(f);
    for (int c = 0; c < 6; ++c) {
      world.Render(c, t, img.data(), 1280);
      det.Detect(img.data(), 1280, 1024, 1280, &obs[c]);
    }
    rec.Reconstruct(ptrs, &points);
    tracker.Update(f, points, &out);
    tracked[f] = ToTrackedPoints(out, points, set);
    for (size_t m = 0; m < t.scene.markers.size(); ++m)
      truth[f].push_back({f, t.timestamp_ns, t.scene.markers[m].label, t.scene.markers[m].position,
                          t.VisibleCameras(m, rig)});
  }
  const MarkerEvaluation e = EvaluateMarkers(tracked, truth);
  Report("pipeline " + MotionName(GetParam()), e);
  ExpectGoodLabels(e);
}

INSTANTIATE_TEST_SUITE_P(Motions, MotionTest,
                         ::testing::Values(MotionKind::kGrasp, MotionKind::kIndexRotation,
                                           MotionKind::kFree),
                         [](const auto& info) {
                           std::string n = MotionName(info.param);
                           n.erase(std::remove(n.begin(), n.end(), '-'), n.end());
                           return n;
                         });

// A smaller hand: its lengths are learnt from 10 s of its own free motion, then every motion is
// labelled with the learnt set.
TEST(MarkerTracker, LabelsASecondSubjectAfterCalibration) {
  const Rig rig = DemoRig();
  SequenceOptions cal;
  cal.subject = "small";
  cal.frames = 10 * 120;
  cal.seed = 77;
  const Sequence capture = MakeSequence(rig, cal);
  const MarkerSet nominal = TwoFinger();
  SubjectCalibrationOptions co;
  co.subject_name = "small";
  SubjectCalibrationReport report;
  const MarkerSet learnt = CalibrateSubject(capture.points, nominal, co, &report);
  std::printf("%s", report.ToText().c_str());
  EXPECT_TRUE(learnt.has_subject);
  EXPECT_EQ(learnt.subject.name, "small");
  EXPECT_NEAR(learnt.subject.scale, 0.9, 0.03);  // configs/subjects/small.yaml is ~90 % of default
  EXPECT_GT(report.frames_used, 1000);
  EXPECT_LT(learnt.scale_max - learnt.scale_min, 0.1);
  // The learnt lengths are this hand's: each nominal is within the lengths the capture showed.
  ASSERT_EQ(report.segments.size(), learnt.segments.size());
  for (size_t k = 0; k < learnt.segments.size(); ++k) {
    const auto& fit = report.segments[k];
    EXPECT_TRUE(fit.learnt) << fit.from << "-" << fit.to;
    EXPECT_GE(learnt.segments[k].nominal_mm, fit.min_seen_mm);
    EXPECT_LE(learnt.segments[k].nominal_mm, fit.max_seen_mm);
    EXPECT_LE(learnt.segments[k].min_mm, fit.min_seen_mm);
    EXPECT_GE(learnt.segments[k].max_mm, fit.max_seen_mm);
  }
  // The wrist-to-index-MP length against the truth of the capture (median over its frames).
  std::vector<double> truth_j4j6;
  for (const auto& rows : capture.truth) {
    Eigen::Vector3d j4 = Eigen::Vector3d::Zero(), j6 = Eigen::Vector3d::Zero();
    for (const TruthRow& r : rows) {
      if (r.label == "J4") j4 = r.position;
      if (r.label == "J6") j6 = r.position;
    }
    truth_j4j6.push_back((j4 - j6).norm());
  }
  std::nth_element(truth_j4j6.begin(), truth_j4j6.begin() + truth_j4j6.size() / 2,
                   truth_j4j6.end());
  const int j4j6 = learnt.FindSegment(learnt.Find("J4"), learnt.Find("J6"));
  EXPECT_NEAR(learnt.segments[j4j6].nominal_mm, truth_j4j6[truth_j4j6.size() / 2], 1.0);

  for (MotionKind kind : {MotionKind::kGrasp, MotionKind::kIndexRotation, MotionKind::kFree}) {
    SequenceOptions so;
    so.subject = "small";
    so.motion = kind;
    const MarkerEvaluation e = Track(MakeSequence(rig, so), learnt);
    Report("small " + MotionName(kind), e);
    ExpectGoodLabels(e);
  }
}

TEST(MarkerTracker, CalibrationNeedsAHand) {
  const std::vector<std::vector<Point3D>> nothing(100);
  EXPECT_THROW(CalibrateSubject(nothing, TwoFinger()), InputError);
}

// The first labelling, from single frames anywhere in the motions (a fresh tracker each time, with
// the next frame to confirm it): never a wrong label, and nearly always the hand.
TEST(MarkerTracker, FirstLabellingFromAnyPose) {
  const Rig rig = DemoRig();
  const MarkerSet set = TwoFinger();
  for (MotionKind kind : {MotionKind::kGrasp, MotionKind::kIndexRotation, MotionKind::kFree}) {
    for (const std::string subject : {"default", "small"}) {
      SequenceOptions so;
      so.motion = kind;
      so.subject = subject;
      so.seed = 5;
      so.stray_rate = 0.3;  // many reflections near the hand
      const Sequence s = MakeSequence(rig, so);
      int tries = 0, found = 0, wrong = 0;
      for (int f = 0; f + 1 < so.frames; f += 60) {
        MarkerTracker tracker(set);
        LabelledFrame out;
        tracker.Update(f, s.points[f], &out);
        EXPECT_EQ(out.measured(), 0);  // held back until the next frame confirms it
        tracker.Update(f + 1, s.points[f + 1], &out);
        ++tries;
        found += out.measured() >= 7;
        wrong += WrongLabels(out, s.points[f + 1], s.truth[f + 1], set);
      }
      EXPECT_EQ(wrong, 0) << MotionName(kind) << " " << subject;
      EXPECT_GE(found, 0.75 * tries) << MotionName(kind) << " " << subject;
    }
  }
}

// Two labels' tracks exchanged (as a wrong assignment would leave them) are put right from their
// segment lengths, in the same frame.
TEST(MarkerTracker, RepairsAnInjectedSwap) {
  const Rig rig = DemoRig();
  const MarkerSet set = TwoFinger();
  SequenceOptions so;
  so.motion = MotionKind::kFree;
  so.frames = 1200;
  const Sequence s = MakeSequence(rig, so);
  MarkerTracker tracker(set);
  LabelledFrame out;
  std::vector<std::vector<TrackedPoint>> tracked(s.points.size());
  const std::vector<std::pair<const char*, const char*>> swaps = {
      {"J2", "J3"}, {"J1", "J9"}, {"J5", "J6"}, {"J7", "J8"}, {"J3", "J4"}};
  size_t next = 0;
  int injected = 0;
  for (size_t f = 0; f < s.points.size(); ++f) {
    if (f >= 200 && f % 200 == 0 && next < swaps.size()) {
      const int a = set.Find(swaps[next].first), b = set.Find(swaps[next].second);
      // Only between markers labelled last frame.
      if (out.markers[a].state == MarkerState::kMeasured &&
          out.markers[b].state == MarkerState::kMeasured) {
        tracker.SwapTracksForTesting(a, b);
        ++injected;
      }
      ++next;
    }
    tracker.Update(static_cast<int64_t>(f), s.points[f], &out);
    tracked[f] = ToTrackedPoints(out, s.points[f], set);
  }
  EXPECT_GE(injected, 4);
  EXPECT_GE(tracker.stats().repairs, injected);
  const MarkerEvaluation e = EvaluateMarkers(tracked, s.truth);
  Report("free, swaps injected", e);
  EXPECT_LE(e.longest_wrong_run, 2);
  EXPECT_EQ(e.labelled_wrong, 0);
  // A repaired fingertip is confirmed by the next frame: a frame unlabelled per swap.
  EXPECT_GE(e.label_accuracy(), 0.998);
}

// A reflection appears where a hidden fingertip is, the fingertip's neighbour hides too, and the
// fingertip comes back beside the reflection, which drifts off. Nothing then checks the fingertip's
// label on the reflection, and the neighbour does not fit it: once the neighbour is back in view,
// both are labelled right again and the reflection is not labelled.
TEST(MarkerTracker, AReflectionGivesBackAHiddenFingertip) {
  const Rig rig = DemoRig();
  const MarkerSet set = TwoFinger();
  SequenceOptions so;
  so.motion = MotionKind::kIndexRotation;
  so.frames = 480;
  so.stray_rate = 0;
  Sequence s = MakeSequence(rig, so);
  auto row = [&](int f, const std::string& label) -> TruthRow& { return RowOf(s.truth[f], label); };
  auto hide = [&](int f, const std::string& label) {
    TruthRow& t = row(f, label);
    auto& pts = s.points[f];
    const size_t before = pts.size();
    pts.erase(
        std::remove_if(pts.begin(), pts.end(),
                       [&](const Point3D& p) { return (p.position - t.position).norm() < 0.5; }),
        pts.end());
    ASSERT_EQ(pts.size() + 1, before) << label << " frame " << f;
    t.visible_cameras.clear();
  };
  const int f0 = 300;
  const Eigen::Vector3d start = row(f0, "J1").position;
  // Away from the fingertip's neighbour.
  const Eigen::Vector3d away = (row(f0, "J1").position - row(f0, "J2").position).normalized();
  for (int f = f0; f < so.frames; ++f) {
    if (f < f0 + 20) hide(f, "J1");
    if (f >= f0 + 2 && f < f0 + 30) hide(f, "J2");
    Point3D stray;
    stray.position = start + 0.6 * (f - f0) * away;
    stray.views = {{0, 0}, {1, 0}};
    s.points[f].push_back(stray);
    s.truth[f].push_back({f, 0, "S95", stray.position, {"cam0", "cam1"}});
  }
  MarkerTracker tracker(set);
  LabelledFrame out;
  std::vector<std::vector<TrackedPoint>> tracked(so.frames), late_tracked;
  std::vector<std::vector<TruthRow>> late_truth;
  for (int f = 0; f < so.frames; ++f) {
    tracker.Update(f, s.points[f], &out);
    tracked[f] = ToTrackedPoints(out, s.points[f], set);
    // From five frames after the neighbour is back.
    if (f >= f0 + 35) {
      late_tracked.push_back(tracked[f]);
      late_truth.push_back(s.truth[f]);
    }
  }
  const MarkerEvaluation late = EvaluateMarkers(late_tracked, late_truth);
  Report("reflection, after", late);
  EXPECT_EQ(late.strays_labelled, 0);
  EXPECT_EQ(late.labelled_wrong, 0);
  EXPECT_EQ(late.unlabelled, 0);
}

// The first frames of a free motion (seed 5) with the index tip hidden: the thumb tip's point is
// about as far from the index's J2 as an index tip would be, so the lengths fit it as J1 as well as
// as J9, and a search alone leaves it out. As the fingers move, its distance to J8 holds while its
// distance to J2 changes. `still`: the first frame's pose held for every frame, so that nothing
// tells the two apart. Points: every marker seen by two cameras, with Gaussian noise.
Sequence HiddenIndexTip(const Sequence& motion, int frames, bool still, uint64_t seed,
                        double noise_mm) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, noise_mm);
  Sequence out;
  for (int f = 0; f < frames; ++f) {
    std::vector<TruthRow> truth = motion.truth[still ? 0 : f];
    std::vector<Point3D> pts;
    for (TruthRow& t : truth) {
      t.frame = f;
      if (t.label == "J1") t.visible_cameras.clear();
      if (t.visible_cameras.size() < 2) continue;
      Point3D p;
      p.position = t.position + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      p.views = {{0, 0}, {1, 0}, {2, 0}};
      pts.push_back(p);
    }
    out.points.push_back(std::move(pts));
    out.truth.push_back(std::move(truth));
  }
  return out;
}

Sequence FreeMotionSeed5(int frames) {
  SequenceOptions so;
  so.seed = 5;
  so.frames = frames;
  so.stray_rate = 0;
  so.noise_mm = 0;
  return MakeSequence(DemoRig(), so);
}

// The first frame whose output names `label` (-1: none), with the wrong labels of all frames.
int FirstLabelled(const Sequence& s, const MarkerSet& set, const MarkerTrackerOptions& options,
                  const std::string& label, int* wrong, MarkerTracker::Stats* stats) {
  MarkerTracker tracker(set, options);
  LabelledFrame out;
  int first = -1;
  *wrong = 0;
  for (size_t f = 0; f < s.points.size(); ++f) {
    tracker.Update(static_cast<int64_t>(f), s.points[f], &out);
    *wrong += WrongLabels(out, s.points[f], s.truth[f], set);
    if (first < 0 && out.markers[set.Find(label)].state == MarkerState::kMeasured)
      first = static_cast<int>(f);
  }
  *stats = tracker.stats();
  return first;
}

TEST(MarkerTracker, KeptDistancesPlaceAFingertipTheLengthsCannot) {
  const MarkerSet set = TwoFinger();
  const Sequence motion = FreeMotionSeed5(60);
  MarkerTrackerOptions off;
  off.rigidity.z = 1e9;
  for (double noise : {0.03, 0.1}) {
    std::vector<int> firsts;
    for (int trial = 0; trial < 10; ++trial) {
      const Sequence s = HiddenIndexTip(motion, 60, /*still=*/false, 100 + trial, noise);
      int wrong = 0, wrong_off = 0;
      MarkerTracker::Stats stats, stats_off;
      const int first = FirstLabelled(s, set, {}, "J9", &wrong, &stats);
      const int first_off = FirstLabelled(s, set, off, "J9", &wrong_off, &stats_off);
      SCOPED_TRACE("noise " + std::to_string(noise) + " trial " + std::to_string(trial));
      EXPECT_EQ(wrong, 0);
      EXPECT_EQ(wrong_off, 0);
      ASSERT_GE(first, 0);
      // The lengths alone take 8 frames or more here.
      EXPECT_GE(first_off, 8);
      EXPECT_LE(first, first_off);
      if (noise < 0.05) {
        EXPECT_GE(stats.rigid_decisions, 1);
        EXPECT_LT(first, first_off);
      }
      firsts.push_back(first);
    }
    std::sort(firsts.begin(), firsts.end());
    std::printf("noise %.2f mm: thumb tip first labelled at frame %d (median), %d (max)\n", noise,
                firsts[firsts.size() / 2], firsts.back());
    if (noise < 0.05) {
      EXPECT_LE(firsts[firsts.size() / 2], 5);
    }
  }
}

// The same start with a reflection: `moving` rides with the index finger (fixed 12 mm off J3);
// otherwise it stays where the hidden index tip could be (22 mm from J2 at the start, along
// J3→J2) while the finger moves on. Returns the frame the thumb tip is first labelled.
int WithReflection(const Sequence& motion, uint64_t seed, bool moving,
                   const MarkerTrackerOptions& options, int* wrong, MarkerTracker::Stats* stats) {
  Sequence s = HiddenIndexTip(motion, 60, /*still=*/false, seed, 0.03);
  auto at = [&](size_t f, const std::string& label) { return RowOf(s.truth[f], label).position; };
  const Eigen::Vector3d fixed = at(0, "J2") + 22 * (at(0, "J2") - at(0, "J3")).normalized();
  for (size_t f = 0; f < s.points.size(); ++f) {
    Point3D p;
    p.position = moving ? Eigen::Vector3d(at(f, "J3") + Eigen::Vector3d(0, 12, 0)) : fixed;
    p.views = {{0, 0}, {1, 0}};
    s.points[f].push_back(p);
    s.truth[f].push_back({static_cast<int64_t>(f), 0, "S5", p.position, {"cam0", "cam1"}});
  }
  return FirstLabelled(s, TwoFinger(), options, "J9", wrong, stats);
}

TEST(MarkerTracker, KeptDistancesWithAReflection) {
  const Sequence motion = FreeMotionSeed5(60);
  MarkerTrackerOptions no_drift;
  no_drift.rigidity.drift_mm = 1e9;
  for (int trial = 0; trial < 5; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    int wrong = 0;
    MarkerTracker::Stats stats;
    const int clean = FirstLabelled(HiddenIndexTip(motion, 60, false, 300 + trial, 0.03),
                                    TwoFinger(), {}, "J9", &wrong, &stats);
    ASSERT_EQ(wrong, 0);
    // Riding with the finger, it is no rival to anything: the decision is as quick.
    EXPECT_EQ(WithReflection(motion, 300 + trial, true, {}, &wrong, &stats), clean);
    EXPECT_EQ(wrong, 0);
    EXPECT_GE(stats.rigid_decisions, 1);
    // Still where the hidden tip could be: it fits J1 by length, but its distance to J2 plainly
    // changes, so it is not given J1 (at most for a frame where the finger turns). Without that
    // test it takes J1 for 22 frames.
    const int still = WithReflection(motion, 300 + trial, false, {}, &wrong, &stats);
    EXPECT_GE(still, 0);
    EXPECT_LE(wrong, 2);
    int wrong_no_drift = 0;
    WithReflection(motion, 300 + trial, false, no_drift, &wrong_no_drift, &stats);
    EXPECT_GE(wrong_no_drift, 10);
    std::printf(
        "still reflection: thumb tip at frame %d (%d without it), wrong labels %d (%d "
        "without the drift test)\n",
        still, clean, wrong, wrong_no_drift);
  }
}

// Nothing moves: the kept distances cannot decide, and must not guess.
TEST(MarkerTracker, AStillHandLeavesTheDisputedFingertipOut) {
  const MarkerSet set = TwoFinger();
  const Sequence motion = FreeMotionSeed5(1);
  for (double noise : {0.03, 0.1}) {
    for (int trial = 0; trial < 20; ++trial) {
      const Sequence s = HiddenIndexTip(motion, 120, /*still=*/true, 200 + trial, noise);
      int wrong = 0;
      MarkerTracker::Stats stats;
      const int first = FirstLabelled(s, set, {}, "J9", &wrong, &stats);
      SCOPED_TRACE("noise " + std::to_string(noise) + " trial " + std::to_string(trial));
      EXPECT_EQ(wrong, 0);
      EXPECT_EQ(first, -1);
      EXPECT_EQ(stats.rigid_decisions, 0);
    }
  }
}

// Frames without points: every label missing, nothing invented; tracking goes on afterwards.
TEST(MarkerTracker, FramesWithNoPoints) {
  const Rig rig = DemoRig();
  const MarkerSet set = TwoFinger();
  SequenceOptions so;
  so.motion = MotionKind::kGrasp;
  so.frames = 600;
  const Sequence s = MakeSequence(rig, so);
  MarkerTracker tracker(set);
  LabelledFrame out;
  const std::vector<Point3D> none;
  std::vector<std::vector<TrackedPoint>> tracked(so.frames);
  std::vector<std::vector<TruthRow>> truth = s.truth;
  for (int f = 0; f < so.frames; ++f) {
    // Two blackouts: 3 frames (within coasting) and 40 frames (the hand is found again).
    const bool dark = (f >= 200 && f < 203) || (f >= 400 && f < 440);
    const auto& pts = dark ? none : s.points[f];
    tracker.Update(f, pts, &out);
    ASSERT_EQ(out.point_labels.size(), pts.size());
    ASSERT_EQ(out.markers.size(), 9u);
    tracked[f] = ToTrackedPoints(out, pts, set);
    if (!dark) continue;
    for (TruthRow& t : truth[f]) t.visible_cameras.clear();  // nothing was seen
    EXPECT_FALSE(out.tracking);
    for (const LabelledMarker& m : out.markers) {
      EXPECT_EQ(m.state, MarkerState::kMissing);
      EXPECT_NE(m.frames_missing, 0);  // frames since last measured, or -1: never
    }
  }
  // Straight after the short blackout every marker seen is labelled again.
  int visible = 0;
  for (const TruthRow& t : s.truth[203])
    visible += t.label[0] == 'J' && t.visible_cameras.size() >= 2;
  EXPECT_EQ(static_cast<int>(tracked[203].size()) -
                std::count_if(tracked[203].begin(), tracked[203].end(),
                              [](const TrackedPoint& p) { return p.label == "unlabeled"; }),
            visible);
  const MarkerEvaluation e = EvaluateMarkers(tracked, truth);
  Report("grasp with blackouts", e);
  EXPECT_EQ(e.labelled_wrong, 0);
  EXPECT_LE(e.recovery_max, 5);
  EXPECT_GE(e.label_accuracy(), 0.995);
}

// 200 points in one frame: bounded time and a defined result, both while tracking and from
// scratch.
TEST(MarkerTracker, FrameWith200Points) {
  const Rig rig = DemoRig();
  const MarkerSet set = TwoFinger();
  SequenceOptions so;
  so.frames = 400;
  so.stray_rate = 0;
  const Sequence s = MakeSequence(rig, so);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ux(-250, 250), uy(0, 300), uz(-250, 250);
  auto crowd = [&](const std::vector<Point3D>& hand) {
    std::vector<Point3D> pts = hand;
    while (pts.size() < 200) {
      Point3D p;
      p.position = {ux(rng), uy(rng), uz(rng)};
      pts.push_back(p);
    }
    std::shuffle(pts.begin(), pts.end(), rng);
    return pts;
  };
  auto micros = [](auto t0) {
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  };
  MarkerTracker tracker(set);
  LabelledFrame out;
  for (int f = 0; f < 300; ++f) tracker.Update(f, s.points[f], &out);
  ASSERT_GE(out.measured(), 7);
  for (int f = 300; f < 305; ++f) {
    const std::vector<Point3D> pts = crowd(s.points[f]);
    const auto t0 = std::chrono::steady_clock::now();
    tracker.Update(f, pts, &out);
    EXPECT_LT(micros(t0), 20000);
    ASSERT_EQ(out.point_labels.size(), 200u);
    EXPECT_EQ(WrongLabels(out, pts, s.truth[f], set), 0);
    EXPECT_GE(out.measured(), 7);
  }
  for (int f = 305; f < 400; ++f) tracker.Update(f, s.points[f], &out);
  EXPECT_EQ(WrongLabels(out, s.points[399], s.truth[399], set), 0);
  EXPECT_GE(out.measured(), 7);

  // From scratch: the search is bounded by search.budget and names nothing it is unsure of.
  MarkerTracker fresh(set);
  for (int f = 100; f < 104; ++f) {
    const std::vector<Point3D> pts = crowd(s.points[f]);
    const auto t0 = std::chrono::steady_clock::now();
    fresh.Update(f, pts, &out);
    EXPECT_LT(micros(t0), 200000);
    EXPECT_EQ(WrongLabels(out, pts, s.truth[f], set), 0);
  }
}

// Points far away, at infinity or NaN are never labelled and do not disturb the hand's labels.
TEST(MarkerTracker, PointsFarAwayAndNotFinite) {
  const Rig rig = DemoRig();
  const MarkerSet set = TwoFinger();
  SequenceOptions so;
  so.frames = 300;
  const Sequence s = MakeSequence(rig, so);
  MarkerTracker tracker(set);
  LabelledFrame out;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (int f = 0; f < 300; ++f) {
    std::vector<Point3D> pts = s.points[f];
    for (const Eigen::Vector3d& p : {Eigen::Vector3d(1e9, -1e9, 1e9), Eigen::Vector3d(nan, 0, 0),
                                     Eigen::Vector3d(0, inf, 0), Eigen::Vector3d(5000, 0, 0)}) {
      Point3D q;
      q.position = p;
      pts.insert(pts.begin() + (f % (pts.size() + 1)), q);
    }
    tracker.Update(f, pts, &out);
    for (size_t i = 0; i < pts.size(); ++i) {
      if (!pts[i].position.allFinite() || pts[i].position.norm() > 2000) {
        EXPECT_EQ(out.point_labels[i], kUnlabeled);
      }
    }
    EXPECT_EQ(WrongLabels(out, pts, s.truth[f], set), 0);
  }
  EXPECT_GE(out.measured(), 7);
}

// Each point carries at most one label and each label at most one point; measured markers name
// their point.
TEST(MarkerTracker, OutputIsConsistent) {
  const Rig rig = DemoRig();
  const MarkerSet set = TwoFinger();
  SequenceOptions so;
  so.frames = 1200;
  so.stray_rate = 0.2;
  const Sequence s = MakeSequence(rig, so);
  MarkerTracker tracker(set);
  LabelledFrame out;
  for (int f = 0; f < so.frames; ++f) {
    tracker.Update(f, s.points[f], &out);
    EXPECT_EQ(out.frame, f);
    ASSERT_EQ(out.point_labels.size(), s.points[f].size());
    std::set<int> seen;
    for (int l : out.point_labels) {
      if (l == kUnlabeled) continue;
      ASSERT_GE(l, 0);
      ASSERT_LT(l, set.size());
      EXPECT_TRUE(seen.insert(l).second) << "label twice in frame " << f;
      EXPECT_EQ(out.markers[l].state, MarkerState::kMeasured);
    }
    for (int l = 0; l < set.size(); ++l) {
      const LabelledMarker& m = out.markers[l];
      if (m.state != MarkerState::kMeasured) continue;
      ASSERT_GE(m.point, 0);
      EXPECT_EQ(out.point_labels[m.point], l);
      EXPECT_EQ(m.position, s.points[f][m.point].position);
      EXPECT_EQ(m.frames_missing, 0);
    }
    EXPECT_EQ(out.tracking, out.measured() > 0);
  }
}

// Gap filling reports hidden markers at their predicted positions, flagged; without it nothing is
// invented.
TEST(MarkerTracker, GapFillingIsFlagged) {
  const Rig rig = DemoRig();
  const MarkerSet set = TwoFinger();
  SequenceOptions so;
  so.motion = MotionKind::kGrasp;  // the index tip hides behind the thumb
  so.frames = 2400;
  const Sequence s = MakeSequence(rig, so);
  MarkerTrackerOptions fill;
  fill.fill.enabled = true;
  fill.fill.max_frames = 12;
  MarkerTracker plain(set), filling(set, fill);
  LabelledFrame a, b;
  int filled = 0;
  double worst = 0;
  std::vector<std::vector<TrackedPoint>> tracked(so.frames);
  for (int f = 0; f < so.frames; ++f) {
    plain.Update(f, s.points[f], &a);
    filling.Update(f, s.points[f], &b);
    for (const LabelledMarker& m : a.markers) EXPECT_NE(m.state, MarkerState::kFilled);
    for (int l = 0; l < set.size(); ++l) {
      const LabelledMarker& m = b.markers[l];
      if (m.state != MarkerState::kFilled) continue;
      EXPECT_EQ(m.point, -1);
      EXPECT_GE(m.frames_missing, 1);
      EXPECT_LE(m.frames_missing, 12);
      ++filled;
      for (const TruthRow& t : s.truth[f])
        if (t.label == set.label(l)) worst = std::max(worst, (t.position - m.position).norm());
    }
    tracked[f] = ToTrackedPoints(b, s.points[f], set);
    size_t n_filled = 0;
    for (const TrackedPoint& p : tracked[f]) n_filled += p.filled;
    EXPECT_EQ(tracked[f].size(), s.points[f].size() + n_filled);
  }
  // The first 12 frames of every gap (seen before and after) are filled.
  int gap_frames = 0;
  for (int l = 0; l < set.size(); ++l) {
    int last_seen = -1;
    for (int f = 0; f < so.frames; ++f) {
      bool seen = false;
      for (const TruthRow& t : s.truth[f])
        seen = seen || (t.label == set.label(l) && t.visible_cameras.size() >= 2);
      if (!seen) continue;
      if (last_seen >= 0) gap_frames += std::min(f - last_seen - 1, 12);
      last_seen = f;
    }
  }
  std::printf("gap frames %d, filled %d\n", gap_frames, filled);
  EXPECT_GT(gap_frames, 20);
  EXPECT_GE(filled, 0.9 * gap_frames);
  EXPECT_LT(worst, 15.0);  // a fingertip predicted from its finger for up to 0.1 s
  const MarkerEvaluation e = EvaluateMarkers(tracked, s.truth);
  EXPECT_EQ(e.ghosts, 0);  // filled points are not counted as ghosts
  EXPECT_GE(e.label_accuracy(), 0.999);
}

// Any marker set made of chains: a bent chain of four markers with a side branch on a rigid
// object that moves and turns, among reflections.
TEST(MarkerTracker, AnyChainMarkerSet) {
  const char* kStick = R"(format: yubi.markerset/1
name: stick
markers: [{label: A}, {label: B}, {label: C}, {label: D}, {label: E}]
chains:
  - {name: main, labels: [A, B, C, D]}
  - {name: branch, labels: [E, C]}
segments:
  - {from: A, to: B, nominal_mm: 30, tolerance_mm: 1}
  - {from: B, to: C, nominal_mm: 45, tolerance_mm: 1}
  - {from: C, to: D, nominal_mm: 60, tolerance_mm: 1}
  - {from: E, to: C, nominal_mm: 25, tolerance_mm: 1}
)";
  const MarkerSet set = MarkerSet::FromYaml(YamlNode::LoadString(kStick, "stick.yaml"));
  // The shape: A-B-C-D bent by 40° at B and 70° at C, E off C to one side.
  std::vector<Eigen::Vector3d> shape = {{0, 0, 0}, {30, 0, 0}};
  shape.push_back(shape[1] + 45 * Eigen::Vector3d(std::cos(0.7), std::sin(0.7), 0));
  shape.push_back(shape[2] + 60 * Eigen::Vector3d(std::cos(1.9), std::sin(1.9), 0.3).normalized());
  shape.push_back(shape[2] + Eigen::Vector3d(0, 0, 25));
  const std::vector<std::string> labels = {"A", "B", "C", "D", "E"};
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0, 0.05);
  std::uniform_real_distribution<double> u(-150, 150), u01(0, 1);
  MarkerTracker tracker(set);
  LabelledFrame out;
  std::vector<std::vector<TrackedPoint>> tracked;
  std::vector<std::vector<TruthRow>> truth;
  const int frames = 2400;
  for (int f = 0; f < frames; ++f) {
    const double t = f / kFps;
    const Eigen::Matrix3d r =
        (Eigen::AngleAxisd(0.9 * std::sin(0.7 * t), Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(0.6 * std::sin(0.4 * t + 1), Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    const Eigen::Vector3d c(120 * std::sin(0.3 * t), 150 + 60 * std::sin(0.5 * t),
                            80 * std::cos(0.2 * t));
    std::vector<Point3D> pts;
    truth.emplace_back();
    for (size_t i = 0; i < shape.size(); ++i) {
      const Eigen::Vector3d p = r * shape[i] + c;
      truth.back().push_back({f, 0, "J" + labels[i], p, {"cam0", "cam1"}});
      // Occasionally hidden.
      if (u01(rng) < 0.02) continue;
      Point3D q;
      q.position = p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      pts.push_back(q);
    }
    for (int i = 0; i < 2; ++i) {
      Point3D q;
      q.position = c + Eigen::Vector3d(u(rng), u(rng), u(rng));
      pts.push_back(q);
      truth.back().push_back({f, 0, "S9" + std::to_string(i), q.position, {}});
    }
    std::shuffle(pts.begin(), pts.end(), rng);
    tracker.Update(f, pts, &out);
    // EvaluateMarkers knows J* labels as markers: name this set's labels likewise.
    std::vector<TrackedPoint> tp = ToTrackedPoints(out, pts, set);
    for (TrackedPoint& p : tp)
      if (p.label != "unlabeled") p.label = "J" + p.label;
    tracked.push_back(std::move(tp));
  }
  // Truth visibility: hidden points count as not visible.
  for (int f = 0; f < frames; ++f)
    for (TruthRow& t : truth[f]) {
      if (t.label[0] != 'J') continue;
      bool present = false;
      for (const TrackedPoint& p : tracked[f])
        present = present || (p.position - t.position).norm() < 1;
      if (!present) t.visible_cameras.clear();
    }
  const MarkerEvaluation e = EvaluateMarkers(tracked, truth);
  Report("stick", e);
  EXPECT_GE(e.label_accuracy(), 0.99);
  EXPECT_EQ(e.labelled_wrong, 0);
  EXPECT_EQ(e.strays_labelled, 0);
}

TEST(MarkerTracker, RejectsBadOptionsAndSets) {
  MarkerTrackerOptions o;
  o.gate.min_mm = 10;
  o.gate.max_mm = 5;
  EXPECT_NE(o.Check().find("gate.min_mm"), std::string::npos);
  EXPECT_THROW(MarkerTracker(TwoFinger(), o), InputError);
  MarkerSet bad = TwoFinger();
  bad.segments[0].min_mm = 100;
  EXPECT_THROW(MarkerTracker(bad, {}), InputError);
}

TEST(MarkerTracker, MarkerPointsForTheCsv) {
  const Rig rig = DemoRig();
  const MarkerSet set = TwoFinger();
  SequenceOptions so;
  so.frames = 10;
  const Sequence s = MakeSequence(rig, so);
  MarkerTracker tracker(set);
  LabelledFrame out;
  for (int f = 0; f < 10; ++f) tracker.Update(f, s.points[f], &out);
  std::vector<MarkerPoint> mp;
  ToMarkerPoints(out, s.points[9], set, &mp);
  ASSERT_EQ(mp.size(), s.points[9].size());
  int named = 0;
  for (size_t i = 0; i < mp.size(); ++i) {
    EXPECT_EQ(mp[i].position, s.points[9][i].position);
    EXPECT_EQ(mp[i].cameras, s.points[9][i].cameras());
    if (mp[i].label != "unlabeled") {
      ++named;
      EXPECT_EQ(set.Find(mp[i].label), out.point_labels[i]);
    }
  }
  EXPECT_EQ(named, out.measured());
}

}  // namespace
}  // namespace yubi

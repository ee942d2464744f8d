// The labeller's parts, each against answers known by construction: the assignment solver
// against every permutation, the marker graph against the two-finger set's own numbers, the label
// search on points placed to fit, segment-length tracking and its noise estimate on lengths of a
// known noise, track prediction on neighbours moved rigidly, and following unlabelled points on
// points moving at known rates. The per-frame tracker and subject calibration are labeler_test.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "tracking/assignment.h"
#include "tracking/label_search.h"
#include "tracking/labeler.h"
#include "tracking/labeler_options.h"
#include "tracking/labelling_frame.h"
#include "tracking/loose_points.h"
#include "tracking/marker_graph.h"
#include "tracking/segment_lengths.h"
#include "tracking/track_prediction.h"

namespace yubi {
namespace {

MarkerSet TwoFinger() {
  return MarkerSet::Load(std::string(YUBI_SOURCE_DIR) + "/configs/markersets/two_finger.yaml");
}

// A chain A-B-C: AB 20 mm (18-22, sd 1), BC 30 mm (27-33, sd 1).
MarkerSet Chain3() {
  MarkerSet s;
  s.name = "chain3";
  s.markers = {{"A", ""}, {"B", ""}, {"C", ""}};
  s.chains = {{"c", {0, 1, 2}}};
  s.segments = {{0, 1, 20, 18, 22, 1}, {1, 2, 30, 27, 33, 1}};
  return s;
}

TEST(MarkerTrackerOptions, AreCheckedAndTheBadFieldNamed) {
  EXPECT_EQ(MarkerTrackerOptions().Check(), "");
  MarkerTrackerOptions o;
  o.gate.min_mm = 10;  // above gate.max_mm
  EXPECT_EQ(o.Check(), "gate.min_mm must not exceed max_mm (10 > 8)");
  o = {};
  o.search.budget = 10;
  EXPECT_EQ(o.Check(), "search.budget must be at least 1000 (is 10)");
  o = {};
  o.predict.neighbour_frames = 2;  // below coast_frames (4)
  EXPECT_EQ(o.Check(), "predict.coast_frames must not exceed neighbour_frames (4 > 2)");
  o = {};
  o.rigidity.ratio = 0.5;
  EXPECT_EQ(o.Check(), "rigidity.ratio must be in [1, 1000000000] (is 0.5)");
  o = {};
  o.fill.max_frames = -1;
  EXPECT_EQ(o.Check(), "fill.max_frames must be at least 0 (is -1)");
  o = {};
  o.reacquire.accept_radius_mm = 7;  // beyond accept_max_mm (6)
  EXPECT_EQ(o.Check(), "reacquire.accept_radius_mm must not exceed accept_max_mm (7 > 6)");
  o = {};
  o.lengths.tolerance_min_mm = std::nan("");
  EXPECT_EQ(o.Check(), "lengths.tolerance_min_mm must be positive (is nan)");
  o = {};
  o = {};
  o.graph.angle_margin_deg = 120;
  try {
    MarkerTracker tracker(TwoFinger(), o);
    ADD_FAILURE() << "an angle margin of 120 degrees was taken";
  } catch (const std::exception& e) {
    EXPECT_STREQ(e.what(),
                 "marker tracker options: graph.angle_margin_deg must be in [0, 90] (is 120)");
  }
}

TEST(Assignment, MatchesEveryPermutation) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 10);
  Assignment a;
  std::vector<int> row_col;
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 1 + trial % 5, m = n + trial % 3;
    std::vector<double> cost(static_cast<size_t>(n) * m);
    for (double& c : cost) c = u(rng);
    if (trial % 4 == 0) cost[0] = Assignment::kForbidden;
    a.Solve(n, m, cost, &row_col);
    double got = 0;
    std::vector<char> used(m, 0);
    for (int r = 0; r < n; ++r) {
      ASSERT_GE(row_col[r], 0);
      ASSERT_FALSE(used[row_col[r]]) << "column given twice";
      used[row_col[r]] = 1;
      got += cost[r * m + row_col[r]];
    }
    // Every injection of the rows into the columns: the columns' permutations, first n of each.
    std::vector<int> cols(m);
    std::iota(cols.begin(), cols.end(), 0);
    double best = 1e300;
    do {
      double c = 0;
      for (int r = 0; r < n; ++r) c += cost[r * m + cols[r]];
      best = std::min(best, c);
    } while (std::next_permutation(cols.begin(), cols.end()));
    EXPECT_NEAR(got, best, 1e-9) << "trial " << trial;
  }
}

TEST(Assignment, KnownSmallProblem) {
  // Rows 0, 1, 2; the cheapest is 0→1, 1→0, 2→2 (1 + 2 + 3 = 6; the diagonal costs 12).
  const std::vector<double> cost = {4, 1, 3,  //
                                    2, 5, 9,  //
                                    8, 7, 3};
  Assignment a;
  std::vector<int> row_col;
  a.Solve(3, 3, cost, &row_col);
  EXPECT_EQ(row_col, (std::vector<int>{1, 0, 2}));
}

TEST(MarkerGraph, TwoFingerSetsNumbers) {
  const MarkerSet s = TwoFinger();
  const MarkerGraph g(s, 3.0);
  const int k = g.k;
  ASSERT_EQ(k, 9);
  auto at = [&](const char* a, const char* b) { return s.Find(a) * k + s.Find(b); };
  EXPECT_EQ(g.seg_of[at("J1", "J2")], g.seg_of[at("J2", "J1")]);
  EXPECT_EQ(g.seg_of[at("J1", "J2")], s.FindSegment(s.Find("J1"), s.Find("J2")));
  EXPECT_EQ(g.seg_of[at("J1", "J3")], -1);
  // Hops: J1-J2-J3-J4-J6; J1 to J9 over the palm link J4-J5 (7), not over the wrist (8).
  EXPECT_EQ(g.hops[at("J1", "J6")], 4);
  EXPECT_EQ(g.hops[at("J1", "J9")], 7);
  // Reach: the sum of the maxima along the path; the least, from two segments in a row.
  EXPECT_DOUBLE_EQ(g.reach_hi[at("J1", "J3")], 26.5 + 39.3);
  EXPECT_DOUBLE_EQ(g.reach_lo[at("J1", "J3")], 0);            // 21.0 - 26.5 < 0
  EXPECT_DOUBLE_EQ(g.reach_lo[at("J3", "J6")], 63.9 - 60.4);  // J4-J6 longer than J3-J4
  EXPECT_DOUBLE_EQ(g.reach_hi[at("J3", "J6")], 60.4 + 80.1);
  // The free ends are the two fingertips (the wrist is on both chains).
  EXPECT_EQ(g.ends, (std::vector<int>{s.Find("J1"), s.Find("J9")}));
  // J2 has J1 and J3; J4 has J3, J6 and J5.
  EXPECT_EQ(g.adj[s.Find("J2")].size(), 2u);
  EXPECT_EQ(g.adj[s.Find("J4")].size(), 3u);
  EXPECT_EQ(HopWeight(1), 1.0);
  EXPECT_EQ(HopWeight(2), 0.5);
  EXPECT_EQ(HopWeight(5), 0.25);
}

TEST(MarkerGraph, AnglesWithTheirMargin) {
  const MarkerSet s = TwoFinger();
  const MarkerGraph g(s, 3.0);
  // At J6 between J4 and J5: 30-62 degrees, 27-65 with the margin.
  const MarkerGraph::Angle* wrist = nullptr;
  for (const MarkerGraph::Angle& an : g.angles)
    if (an.at == s.Find("J6")) wrist = &an;
  ASSERT_NE(wrist, nullptr);
  EXPECT_NEAR(wrist->cos_hi, std::cos(27 * M_PI / 180), 1e-12);
  EXPECT_NEAR(wrist->cos_lo, std::cos(65 * M_PI / 180), 1e-12);
  auto at_deg = [&](double deg) {
    const double r = deg * M_PI / 180;
    return AngleOk(*wrist, Eigen::Vector3d::Zero(), Eigen::Vector3d(10, 0, 0),
                   Eigen::Vector3d(20 * std::cos(r), 20 * std::sin(r), 0));
  };
  EXPECT_FALSE(at_deg(26));
  EXPECT_TRUE(at_deg(28));
  EXPECT_TRUE(at_deg(64));
  EXPECT_FALSE(at_deg(66));
  // No direction at all: never within limits.
  EXPECT_FALSE(
      AngleOk(*wrist, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0)));
}

// The search over all labels and points, as the first labelling runs it.
void SearchAll(LabelSearch* search, const MarkerSet& s, const std::vector<Eigen::Vector3d>& pts,
               int64_t budget = 100000) {
  search->Begin(&pts, 4.0, budget);
  search->free_labels.clear();
  for (int l = 0; l < s.size(); ++l) {
    search->fixed[l] = -1;
    search->free_labels.push_back(l);
    search->raw[l].clear();
    for (int p = 0; p < static_cast<int>(pts.size()); ++p) search->raw[l].push_back({p, 0.0});
    search->miss[l] = 12;
  }
  search->max_missing = 0;
  for (size_t j = 0; j < s.segments.size(); ++j) {
    const MarkerSet::Segment& seg = s.segments[j];
    search->seg[j] = {seg.min_mm, seg.max_mm, seg.nominal_mm, 1 / seg.sd_mm};
  }
  search->Run(7);
}

TEST(LabelSearch, FindsTheOnlyFit) {
  const MarkerSet s = Chain3();
  const MarkerGraph g(s, 0);
  LabelSearch search(g);
  // A, B, C where they fit (AB 20.5: cost 0.25; BC 30), a far point and one 25 mm from B.
  const std::vector<Eigen::Vector3d> pts = {
      {100, 100, 100}, {20.5, 0, 0}, {0, 0, 0}, {20.5, 30, 0}, {20.5, 0, 25}};
  SearchAll(&search, s, pts);
  ASSERT_TRUE(search.found());
  EXPECT_FALSE(search.exhausted());
  EXPECT_EQ(search.best_point(0), 2);
  EXPECT_EQ(search.best_point(1), 1);
  EXPECT_EQ(search.best_point(2), 3);
  EXPECT_NEAR(search.best_cost(), 0.25, 1e-12);
  EXPECT_EQ(search.best_tag(), 7);
  for (int l = 0; l < 3; ++l) EXPECT_FALSE(search.ambiguous(l)) << l;
}

TEST(LabelSearch, RivalsWithinTheMarginDisputeALabel) {
  const MarkerSet s = Chain3();
  const MarkerGraph g(s, 0);
  LabelSearch search(g);
  // C fits at (20, 30, 0) and at (20, -30, 0) alike: C is disputed, A and B are not.
  const std::vector<Eigen::Vector3d> pts = {{0, 0, 0}, {20, 0, 0}, {20, 30, 0}, {20, -30, 0}};
  SearchAll(&search, s, pts);
  ASSERT_TRUE(search.found());
  EXPECT_EQ(search.solutions(), 2);
  EXPECT_TRUE(search.ambiguous(2));
  EXPECT_FALSE(search.ambiguous(0));
  EXPECT_FALSE(search.ambiguous(1));
  EXPECT_TRUE(search.Disputes(0, 1));
  // Settling on one drops the other.
  search.Settle(1);
  EXPECT_EQ(search.solutions(), 1);
  EXPECT_FALSE(search.ambiguous(2));
}

TEST(LabelSearch, ABudgetThatRunsOutDecidesNothing) {
  const MarkerSet s = Chain3();
  const MarkerGraph g(s, 0);
  LabelSearch search(g);
  std::vector<Eigen::Vector3d> pts;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-40, 40);
  for (int i = 0; i < 60; ++i) pts.push_back({u(rng), u(rng), u(rng)});
  SearchAll(&search, s, pts, 1000);
  EXPECT_TRUE(search.exhausted());
  EXPECT_GT(search.evals(), 1000);
}

TEST(SegmentLengths, FollowsALengthAndJudgesByIt) {
  const MarkerSet s = TwoFinger();
  const MarkerTrackerOptions o;
  SegmentLengths lengths(s, o);
  const int j1j2 = s.FindSegment(s.Find("J1"), s.Find("J2"));
  double lo, hi;
  lengths.Range(j1j2, &lo, &hi);
  EXPECT_DOUBLE_EQ(lo, 17.0 * 0.85 - o.graph.range_margin_mm);
  EXPECT_DOUBLE_EQ(hi, 26.5 * 1.15 + o.graph.range_margin_mm);
  // Not tracked: the range alone.
  EXPECT_TRUE(lengths.Fits(j1j2, 15.0, 0));
  EXPECT_FALSE(lengths.Fits(j1j2, 13.0, 0));
  // The first length starts the track at the widest tolerance.
  lengths.Update(j1j2, 22.0, 0);
  EXPECT_TRUE(lengths.track(j1j2).valid);
  EXPECT_DOUBLE_EQ(lengths.Expected(j1j2, 1), 22.0);
  EXPECT_NEAR(lengths.Tolerance(j1j2, 1), o.lengths.tolerance_mm + o.lengths.growth_mm, 1e-12);
  // A length that keeps still narrows the tolerance down to its floor.
  for (int f = 1; f <= 200; ++f) lengths.Update(j1j2, 22.0, f);
  EXPECT_NEAR(lengths.Tolerance(j1j2, 201), o.lengths.tolerance_min_mm + o.lengths.growth_mm, 1e-9);
  EXPECT_TRUE(lengths.Fits(j1j2, 22.8, 201));
  EXPECT_FALSE(lengths.Fits(j1j2, 23.0, 201));
  // One beyond the tolerance is not trusted: nothing changes.
  lengths.Update(j1j2, 25.0, 201);
  EXPECT_EQ(lengths.track(j1j2).frame, 200);
  EXPECT_DOUBLE_EQ(lengths.Expected(j1j2, 202), 22.0);
  // A length growing 0.05 mm a frame (a finger flexing) is followed with its rate.
  for (int f = 201; f <= 400; ++f) lengths.Update(j1j2, 22.0 + 0.05 * (f - 200), f);
  EXPECT_NEAR(lengths.track(j1j2).rate, 0.05, 1e-3);
  EXPECT_NEAR(lengths.Expected(j1j2, 401), 22.0 + 0.05 * 201, 0.02);
  lengths.Reset();
  EXPECT_FALSE(lengths.track(j1j2).valid);
}

TEST(LengthNoise, HalfTheMeanSquareChangeIsTheVariance) {
  // Two segments whose lengths are drawn about fixed values with 0.1 mm of noise: a frame-to-frame
  // change has variance 2 σ², the estimate σ² = 0.01 mm².
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0, 0.1);
  LengthNoise n(2);
  EXPECT_FALSE(n.known());
  for (int f = 0; f < 3000; ++f) {
    n.Add(0, 30 + noise(rng), f, true);
    n.Add(1, 50 + noise(rng), f, true);
  }
  EXPECT_TRUE(n.known());
  EXPECT_EQ(n.samples(), 2 * 2999);
  EXPECT_NEAR(n.variance(), 0.01, 0.003);
  // The first length, a gap, or a length of a label held back gives no sample.
  LengthNoise m(1);
  m.Add(0, 30, 0, true);
  m.Add(0, 31, 2, true);
  m.Add(0, 32, 3, false);
  EXPECT_EQ(m.samples(), 0);
  m.Add(0, 32.5, 4, true);
  EXPECT_EQ(m.samples(), 1);
  EXPECT_DOUBLE_EQ(m.variance(), 0.5 * 0.25);
}

TEST(TrackGates, ByPredictionErrorAndGap) {
  MarkerTrackerOptions o;
  const TrackGates gates(o);
  MarkerTrack t;
  t.err2 = 0;
  EXPECT_DOUBLE_EQ(gates.Track(t, 1), o.gate.min_mm);
  t.err2 = 100;
  EXPECT_DOUBLE_EQ(gates.Track(t, 1), o.gate.max_mm);
  EXPECT_DOUBLE_EQ(gates.Track(t, 3), o.gate.max_mm + 2 * o.gate.growth_mm);
  t.err2 = 0.25;  // RMS 0.5 mm: 6 sigmas, 3 mm
  EXPECT_DOUBLE_EQ(gates.Track(t, 1), 3.0);
  EXPECT_DOUBLE_EQ(gates.InitialErr2(), std::pow(o.gate.max_mm / o.gate.sigmas, 2));
  EXPECT_DOUBLE_EQ(gates.Accept(10),
                   o.reacquire.accept_radius_mm + 10 * o.reacquire.accept_growth_mm);
  EXPECT_DOUBLE_EQ(gates.Accept(100000), o.reacquire.accept_max_mm);
  EXPECT_DOUBLE_EQ(gates.Reacquire(8), o.reacquire.gate_mm + 8 * o.reacquire.growth_mm);
  EXPECT_DOUBLE_EQ(gates.Reacquire(100000), o.reacquire.max_mm);
}

// The nine labels at frame 0, and where a rigid motion puts them later.
struct Hand {
  std::vector<Eigen::Vector3d> at0;
  Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
};

Hand AHand() {
  Hand h;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-60, 60);
  for (int i = 0; i < 9; ++i) h.at0.push_back({u(rng), u(rng), u(rng)});
  h.motion = Eigen::Translation3d(12, -30, 7) *
             Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized());
  return h;
}

// Tracks of every label measured at frame 0 (J1 moving at `vel`).
std::vector<MarkerTrack> TracksAt0(const Hand& h, const Eigen::Vector3d& vel) {
  std::vector<MarkerTrack> tracks(9);
  for (int l = 0; l < 9; ++l) {
    MarkerTrack& t = tracks[l];
    t.alive = true;
    t.pos = h.at0[l];
    t.vel = l == 0 ? vel : Eigen::Vector3d::Zero();
    t.last_frame = 0;
    t.snap = h.at0;
    t.snap_valid = (uint64_t{1} << 9) - 1;
  }
  return tracks;
}

// Frame `now` with every label but J1 measured where the motion put it; J1 is missing.
LabellingFrame MovedFrame(const Hand& h, int64_t now, uint64_t measured = 0x1fe) {
  LabellingFrame f;
  f.now = now;
  for (int l = 1; l < 9; ++l) f.pts.push_back(h.motion * h.at0[l]);
  f.valid.assign(f.pts.size(), 1);
  f.Clear(9);
  f.held.assign(9, 0);
  for (int l = 1; l < 9; ++l)
    if ((measured >> l) & 1) f.Assign(l, l - 1);
  return f;
}

TEST(TrackPredictor, ConstantVelocityWhileCoasting) {
  const MarkerSet s = TwoFinger();
  const MarkerTrackerOptions o;
  const MarkerGraph g(s, o.graph.angle_margin_deg);
  const TrackPredictor predictor(g, o);
  const Hand h = AHand();
  const auto tracks = TracksAt0(h, {1, -2, 0.5});
  Eigen::Vector3d p;
  ASSERT_TRUE(predictor.Predict(tracks, 0, MovedFrame(h, 3), &p));
  EXPECT_LT((p - (h.at0[0] + 3 * Eigen::Vector3d(1, -2, 0.5))).norm(), 1e-12);
}

TEST(TrackPredictor, MovesWithItsNeighboursAfterAGap) {
  const MarkerSet s = TwoFinger();
  const MarkerTrackerOptions o;
  const MarkerGraph g(s, o.graph.angle_margin_deg);
  const TrackPredictor predictor(g, o);
  const Hand h = AHand();
  const auto tracks = TracksAt0(h, {1, 0, 0});
  const Eigen::Vector3d truth = h.motion * h.at0[0];
  Eigen::Vector3d p;
  // From the chain: J2, J3 and a third label moved rigidly.
  ASSERT_TRUE(predictor.PredictFromChain(tracks[0], 0, MovedFrame(h, 20), &p));
  EXPECT_LT((p - truth).norm(), 1e-9);
  ASSERT_TRUE(predictor.Predict(tracks, 0, MovedFrame(h, 20), &p));
  EXPECT_LT((p - truth).norm(), 1e-9);
  // With only labels off the chain measured (J5, J7, J8: not J2, J3), the rigid fit.
  const uint64_t off_chain = (1u << 4) | (1u << 6) | (1u << 7);
  EXPECT_FALSE(predictor.PredictFromChain(tracks[0], 0, MovedFrame(h, 20, off_chain), &p));
  ASSERT_TRUE(predictor.Predict(tracks, 0, MovedFrame(h, 20, off_chain), &p));
  EXPECT_LT((p - truth).norm(), 1e-9);
  // Missing too long, or never seen: no prediction.
  EXPECT_FALSE(predictor.Predict(tracks, 0, MovedFrame(h, o.predict.neighbour_frames + 1), &p));
  std::vector<MarkerTrack> unseen = tracks;
  unseen[0].alive = false;
  EXPECT_FALSE(predictor.Predict(unseen, 0, MovedFrame(h, 2), &p));
}

TEST(DistanceSeries, SlopeOfALinearDistance) {
  // d grows 0.3 mm a frame; t counts frames back, so the slope against t is -0.3.
  DistanceSeries sr;
  for (int f = 0; f < 12; ++f) {
    sr.Age();
    sr.Add(5 + 0.3 * f);
  }
  EXPECT_EQ(sr.n, 12);
  EXPECT_NEAR(sr.Slope(), -0.3, 1e-9);
  EXPECT_GT(sr.Sxx(), 0);
}

TEST(LoosePoints, FollowsPointsAndTheTrendsOfTheirDistances) {
  // Two labels A-B; A at the origin, B 20 mm away. Unlabelled: P receding from A at 0.5 mm a
  // frame, Q keeping 15 mm from A while it moves; and a point far from the hand, never followed.
  MarkerSet s;
  s.markers = {{"A", ""}, {"B", ""}};
  s.chains = {{"c", {0, 1}}};
  s.segments = {{0, 1, 20, 15, 25, 1}};
  const MarkerGraph g(s, 0);
  LoosePoints loose(2, 3.0, 30.0);
  LabellingFrame f;
  auto frame = [&](int t) {
    f.now = t;
    const double a = 0.02 * t;
    f.pts = {{0, 0, 0},
             {20, 0, 0},
             {0, 10 + 0.5 * t, 0},
             {15 * std::cos(a), 0, 15 * std::sin(a)},
             {500, 500, 500}};
    f.valid.assign(f.pts.size(), 1);
    loose.Follow(f);
    f.Clear(2);
    f.held.assign(2, 0);
    f.Assign(0, 0);
    f.Assign(1, 1);
  };
  for (int t = 0; t < 10; ++t) {
    frame(t);
    loose.Record(f);
  }
  EXPECT_EQ(loose.size(), 2);  // P and Q; the far point is beyond any segment's reach
  frame(10);
  EXPECT_GE(loose.follows(2), 0);
  EXPECT_GE(loose.follows(3), 0);
  EXPECT_EQ(loose.follows(4), -1);
  double slope, z;
  // B at P: its distance to A trends 0.5 mm a frame; with 0.1 mm noise, many standard errors.
  ASSERT_TRUE(loose.Trend(g, 1, 2, f, 2, 0.01, &slope, &z));
  EXPECT_NEAR(slope, 0.5, 1e-9);
  EXPECT_GT(z, 20);
  // B at Q: it keeps its distance.
  ASSERT_TRUE(loose.Trend(g, 1, 3, f, 2, 0.01, &slope, &z));
  EXPECT_NEAR(slope, 0, 1e-9);
  // Too few frames behind it, or a point not followed: not known.
  EXPECT_FALSE(loose.Trend(g, 1, 2, f, 20, 0.01, &slope, &z));
  EXPECT_FALSE(loose.Trend(g, 1, 4, f, 2, 0.01, &slope, &z));
  // A jump in frame numbers, or a reset, ends the following.
  loose.Record(f);
  f.now = 12;
  loose.Follow(f);
  EXPECT_EQ(loose.follows(2), -1);
  loose.Reset();
  EXPECT_EQ(loose.size(), 0);
}

}  // namespace
}  // namespace yubi

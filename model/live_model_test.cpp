// The subject's model live, against the simulated subject's truth: the demo's model
// (configs/subjects/default.model.yaml) applied as the service applies it, to the markers the
// labeller names in 60 s of free motion of a seed it was not fitted to, with the full marker set
// and with the reduced set; and hidden joint markers filled by it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "model/joints.h"
#include "sim/world.h"
#include "tracking/labeler.h"

namespace yubi {
namespace {

constexpr double kFps = 120;
constexpr std::array<int, 4> kModelled = {2, 3, 7, 8};  // the joints the model is judged on

std::string Configs() { return std::string(YUBI_SOURCE_DIR) + "/configs"; }

// Hidden in turn: joint marker J2, J3, J7, J8 (the joints the model gives and does not need for its
// frame) for 1 s every hide_every s; the joint number hidden at frame f, or -1.
int HiddenJoint(int f, int hide_every) {
  if (hide_every <= 0) return -1;
  const int sec = f / static_cast<int>(kFps);
  return sec % hide_every == 1 ? kModelled[static_cast<size_t>((sec / hide_every) % 4)] : -1;
}

// One frame of the live path: the truth of all nine markers, and the points reconstruction gives
// (markers worn and seen by two or more cameras, plus 0.05 mm noise, with the moving stray).
struct LiveFrame {
  std::array<Eigen::Vector3d, kNumJoints> truth;
  std::vector<Point3D> points;
};

std::vector<LiveFrame> LiveSequence(uint64_t seed, int frames, const std::vector<std::string>& worn,
                                    int hide_every = 0, bool occlusion = true) {
  const Rig rig = Rig::Load(Configs() + "/demo_rig.yaml");
  SimOptions o;
  o.motion.kind = MotionKind::kFree;
  o.motion.seed = seed;
  o.motion.moving_strays = 1;
  o.markers_worn = worn;
  o.render.occlusion = occlusion;
  const SyntheticWorld world(rig, o, kFps);
  std::mt19937_64 rng(seed * 31 + 7);
  std::normal_distribution<double> noise(0, 0.05);
  std::vector<LiveFrame> out(static_cast<size_t>(frames));
  for (int f = 0; f < frames; ++f) {
    const FrameTruth t = world.Truth(f);
    LiveFrame& lf = out[static_cast<size_t>(f)];
    for (size_t m = 0; m < t.scene.markers.size(); ++m) {
      const SceneMarker& mk = t.scene.markers[m];
      const int j = JointIndex(mk.label);
      if (j >= 0) lf.truth[static_cast<size_t>(j)] = mk.position;
      if (j >= 0 && HiddenJoint(f, hide_every) == j + 1) continue;
      if (t.VisibleCameras(m, rig).size() < 2) continue;
      Point3D p;
      // z, y, x: the draws in a fixed order (a constructor's arguments are evaluated in no set
      // order; GCC takes them right to left, clang left to right).
      const double nz = noise(rng), ny = noise(rng), nx = noise(rng);
      p.position = mk.position + Eigen::Vector3d(nx, ny, nz);
      p.views = {{0, 0}, {1, 0}};
      lf.points.push_back(p);
    }
  }
  return out;
}

struct LiveFigures {
  int frames = 0;
  std::array<double, 4> model_rmse{};  // model_pos vs truth, J2 J3 J7 J8
  std::array<int, 4> model_n{};
  std::array<double, 4> stream_rmse{};  // the streamed joint (measured or model) vs truth
  std::array<int, 4> stream_n{};
  std::array<double, kNumFlexions> flexion_rmse{};
  std::array<int, kNumFlexions> flexion_n{};
  int fallback = 0;
  // Filled joints: frames a joint marker was hidden from the cameras (hide_every) and the stream
  // said `model`, and frames it said `model` while the marker was there to measure.
  int filled_right = 0, filled_wrong = 0, hidden = 0;
  std::array<double, kNumOutputJoints> filled_sq{};  // per slot (J2, J3, J4, J5, J7, J8)
  std::array<int, kNumOutputJoints> filled_n{};
};

LiveFigures RunLive(const RegressionModel& model, const MarkerSet& set,
                    const std::vector<LiveFrame>& seq, int hide_every = 0) {
  MarkerTracker tracker(set);
  LabelledFrame out;
  std::vector<MarkerPoint> pts;
  HandJoints hand;
  LiveFigures fig;
  std::array<double, 4> msq{}, ssq{};
  std::array<double, kNumFlexions> fsq{};
  for (size_t f = 0; f < seq.size(); ++f) {
    const LiveFrame& lf = seq[f];
    tracker.Update(static_cast<int64_t>(f), lf.points, &out);
    MarkerFrame mf;
    mf.frame = static_cast<int64_t>(f);
    ToMarkerPoints(out, lf.points, set, &mf.points);
    EstimateHandJoints(&model, &mf, &hand);
    ++fig.frames;
    fig.fallback += hand.estimate.ok && hand.estimate.fallback;
    for (size_t i = 0; i < kModelled.size(); ++i) {
      const int j = kModelled[i] - 1;
      if (hand.estimate.ok) {
        msq[i] +=
            (hand.estimate.joint(kModelled[i]) - lf.truth[static_cast<size_t>(j)]).squaredNorm();
        ++fig.model_n[i];
      }
      if (hand.markers.Has(j)) {
        ssq[i] += (hand.markers.pos[j] - lf.truth[static_cast<size_t>(j)]).squaredNorm();
        ++fig.stream_n[i];
      }
    }
    LabelledMarkers truth;
    for (int j = 0; j < kNumJoints; ++j) truth.Set(j, lf.truth[static_cast<size_t>(j)]);
    for (int i = 0; i < kNumFlexions; ++i) {
      const double got = hand.flexion_deg[static_cast<size_t>(i)];
      if (std::isnan(got)) continue;
      const double d = got - FlexionDeg(truth, i);
      fsq[static_cast<size_t>(i)] += d * d;
      ++fig.flexion_n[static_cast<size_t>(i)];
    }
    if (hide_every > 0) {
      const int hidden_joint = HiddenJoint(static_cast<int>(f), hide_every);
      for (int s = 0; s < kNumOutputJoints; ++s) {
        const int j = kOutputJoints[s] - 1;
        const bool is_model = hand.source[static_cast<size_t>(j)] == PointSource::kModel;
        if (kOutputJoints[s] == hidden_joint) {
          ++fig.hidden;
          if (is_model) {
            ++fig.filled_right;
            fig.filled_sq[static_cast<size_t>(s)] +=
                (hand.markers.pos[j] - lf.truth[static_cast<size_t>(j)]).squaredNorm();
            ++fig.filled_n[static_cast<size_t>(s)];
          }
        } else if (is_model) {
          ++fig.filled_wrong;
        }
      }
    }
  }
  for (size_t i = 0; i < 4; ++i) {
    fig.model_rmse[i] = std::sqrt(msq[i] / std::max(1, fig.model_n[i]));
    fig.stream_rmse[i] = std::sqrt(ssq[i] / std::max(1, fig.stream_n[i]));
  }
  for (int i = 0; i < kNumFlexions; ++i)
    fig.flexion_rmse[static_cast<size_t>(i)] =
        std::sqrt(fsq[static_cast<size_t>(i)] / std::max(1, fig.flexion_n[static_cast<size_t>(i)]));
  return fig;
}

void Print(const char* name, const LiveFigures& f) {
  std::printf("%s: %d frames (%d from the fallback)\n", name, f.frames, f.fallback);
  std::printf("  joint   model RMSE mm (frames)   streamed RMSE mm (frames)\n");
  for (size_t i = 0; i < 4; ++i)
    std::printf("  J%d      %6.2f (%d)            %6.2f (%d)\n", kModelled[i], f.model_rmse[i],
                f.model_n[i], f.stream_rmse[i], f.stream_n[i]);
  std::printf("  flexion RMSE deg:");
  for (int i = 0; i < kNumFlexions; ++i)
    std::printf(" %s %.2f", FlexionName(i), f.flexion_rmse[static_cast<size_t>(i)]);
  std::printf("\n");
}

// The demo's model follows the simulated subject on a free motion it was not fitted to.
TEST(LiveModel, FullSetOnAHeldOutSeed) {
  const RegressionModel model = RegressionModel::Load(Configs() + "/subjects/default.model.yaml");
  const MarkerSet set = MarkerSet::Load(Configs() + "/markersets/two_finger.yaml");
  const LiveFigures f = RunLive(model, set, LiveSequence(7, 60 * 120, {}));
  Print("full set, free motion seed 7, 60 s", f);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_GT(f.model_n[i], 5000) << "J" << kModelled[i];
    EXPECT_LE(f.model_rmse[i], 3.0) << "J" << kModelled[i];
  }
  for (int i = 0; i < kNumFlexions; ++i)
    EXPECT_LE(f.flexion_rmse[static_cast<size_t>(i)], 3.0) << FlexionName(i);
}

// With only J1, J4, J5, J6, J9 worn (the subject's reduced set, with its fingertips' workspaces)
// the model's fallback gives J2, J3, J7, J8 in every frame the five are labelled (nearly nine in
// ten: the rest is occlusion). The fallback is of degree 3: the index's links follow from its
// tip's place along a curve. The thumb's MP and IP do not follow from its tip: the simulated thumb
// turns four joints (CM flexion and abduction, MP, IP) independently for the tip's three
// coordinates. In the subject's range-of-motion capture, two moments more than 2 s apart with the
// thumb tip in the same 3 mm cube of the hand frame differ by 5.3 deg (MP) and 9.2 deg (IP) RMS:
// no estimate from these markers can do better than about that, and these bounds say so.
TEST(LiveModel, ReducedSetOnAHeldOutSeed) {
  const RegressionModel model = RegressionModel::Load(Configs() + "/subjects/default.model.yaml");
  const MarkerSet set = MarkerSet::Load(Configs() + "/subjects/default.reduced.yaml");
  const LiveFigures f =
      RunLive(model, set, LiveSequence(7, 60 * 120, {"J1", "J4", "J5", "J6", "J9"}));
  Print("reduced set, free motion seed 7, 60 s", f);
  EXPECT_EQ(f.fallback, f.model_n[0]);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_GT(f.model_n[i], 6000) << "J" << kModelled[i];
    EXPECT_LE(f.model_rmse[i], 4.0) << "J" << kModelled[i];
  }
  const double bound_deg[kNumFlexions] = {3, 3, 3, 3, 7, 13};  // index MP PIP DIP, thumb CM MP IP
  for (int i = 0; i < kNumFlexions; ++i)
    EXPECT_LE(f.flexion_rmse[static_cast<size_t>(i)], bound_deg[i]) << FlexionName(i);
}

// Each joint marker J2, J3, J7, J8 hidden in turn for 1 s every 2 s (nothing else hides them
// here): the stream fills those frames from the model, near the truth, and says `model` for them
// only — but for the odd frame where the labeller has not named the marker yet as it reappears
// (a label found again is named when the next frame follows it). J4 and J5 define the hand frame:
// without one of them there is no model estimate at all.
TEST(LiveModel, HiddenJointMarkersAreFilledAndSaidSo) {
  const RegressionModel model = RegressionModel::Load(Configs() + "/subjects/default.model.yaml");
  const MarkerSet set = MarkerSet::Load(Configs() + "/markersets/two_finger.yaml");
  const LiveFigures f = RunLive(model, set, LiveSequence(8, 16 * 120, {}, 2, false), 2);
  std::printf("hidden in turn: %d joint-frames hidden, %d said model, %d said model while seen\n",
              f.hidden, f.filled_right, f.filled_wrong);
  EXPECT_EQ(f.hidden, 8 * 120);
  EXPECT_GE(f.filled_right, f.hidden - 5);
  EXPECT_LE(f.filled_wrong, 10);
  for (int s = 0; s < kNumOutputJoints; ++s) {
    if (kOutputJoints[s] == 4 || kOutputJoints[s] == 5) continue;
    const double rmse = std::sqrt(f.filled_sq[static_cast<size_t>(s)] /
                                  std::max(1, f.filled_n[static_cast<size_t>(s)]));
    std::printf("  J%d hidden %d frames, filled RMSE %.2f mm\n", kOutputJoints[s],
                f.filled_n[static_cast<size_t>(s)], rmse);
    EXPECT_GE(f.filled_n[static_cast<size_t>(s)], 2 * 120 - 3) << "J" << kOutputJoints[s];
    EXPECT_LE(rmse, 4.0) << "J" << kOutputJoints[s];
  }
}

}  // namespace
}  // namespace yubi

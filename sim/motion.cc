#include "sim/motion.h"

#include <cmath>
#include <deque>
#include <mutex>

#include "util/error.h"

namespace yubi {
namespace {

constexpr double kDeg = M_PI / 180.0;

double Lerp(const double (&range)[2], double s01) { return range[0] + (range[1] - range[0]) * s01; }
double Unit(double s) { return 0.5 + 0.5 * s; }  // [-1, 1] → [0, 1]

struct StrayPaths {
  std::vector<std::array<SmoothSignal, 3>> paths;
  Volume volume;
  void Add(double t, Scene* scene) const {
    for (size_t i = 0; i < paths.size(); ++i) {
      const Eigen::Vector3d p(paths[i][0](t), paths[i][1](t), paths[i][2](t));
      scene->markers.push_back({"S" + std::to_string(i + 1),
                                volume.centre + p.cwiseProduct(volume.half_size) * 0.9, 2.0});
    }
  }
};

StrayPaths MakeStrays(std::mt19937_64& rng, const MotionOptions& o) {
  StrayPaths s;
  s.volume = o.volume;
  for (int i = 0; i < o.moving_strays; ++i)
    s.paths.push_back({SmoothSignal(rng, 0.03, 0.15), SmoothSignal(rng, 0.03, 0.15),
                       SmoothSignal(rng, 0.03, 0.15)});
  return s;
}

class HandMotion : public Motion {
 public:
  explicit HandMotion(const MotionOptions& o) : o_(o), rng_(o.seed * 0x9E3779B97F4A7C15ull + 17) {
    for (auto& s : signals_) s = SmoothSignal(rng_, 0.08, 0.5);
    for (auto& s : wrist_) s = SmoothSignal(rng_, 0.03, 0.2);
    // Where the wrist rests: the hand (≈ 150 mm long along +X) centred in the volume.
    rest_ = Eigen::Isometry3d::Identity();
    rest_.translation() = o.volume.centre + Eigen::Vector3d(-75, -20, 10);
    strays_ = MakeStrays(rng_, o);
    period_ = std::uniform_real_distribution<double>(2.2, 2.8)(rng_);
  }

  Scene At(double t) const override {
    const HandPose pose = *HandPoseAt(t);
    const HandState hand = ComputeHand(o_.hand, pose);
    Scene scene;
    const auto& labels = HandMarkerLabels();
    for (int i = 0; i < kHandMarkers; ++i)
      scene.markers.push_back({labels[i], hand.markers[i], o_.hand.marker_radius});
    scene.occluders = hand.capsules;
    strays_.Add(t, &scene);
    return scene;
  }

  // The fingers follow the motion's target pose, but real fingers cannot pass through each other.
  // The pose is integrated from t = 0 in steps of kStep: each step moves every joint toward its
  // target, no faster than kMaxSpeed, and stops where thumb and index touch; blocked, they slide
  // along each other joint by joint where that is free. Unblocked, the pose is the target exactly.
  // States are kept once a second for the last kKeptStates seconds reached, so any recent t is
  // reached from the one before it (an older t from the start again, to the same pose): a motion
  // that runs for hours holds constant memory.
  size_t kept_states() const override {
    std::lock_guard<std::mutex> lock(mu_);
    return kept_.size();
  }

  std::optional<HandPose> HandPoseAt(double t) const override {
    if (t <= 0) return Start();
    const int64_t k = static_cast<int64_t>(std::floor(t / kStep + 1e-9));
    std::lock_guard<std::mutex> lock(mu_);
    HandPose p = StateAt(k);
    const double rest = t - k * kStep;
    if (rest > 1e-12) p = Step(p, TargetPose(t), rest);
    return p;
  }

 private:
  static constexpr double kStep = 1.0 / 960;  // s
  static constexpr double kMaxSpeed = 200.0;  // degrees per second, any joint
  static constexpr int64_t kKeepEvery = 960;  // steps between kept states
  static constexpr size_t kKeptStates = 64;   // kept states, the newest

  HandPose Start() const {
    HandPose open;  // the default pose has the fingers apart
    open.world_from_hand = rest_;
    return StopAtContact(o_.hand, open, TargetPose(0));
  }

  // The state after step k (mu_ held).
  HandPose StateAt(int64_t k) const {
    if (kept_.empty()) {
      kept_.push_back(Start());
      kept_first_ = 0;
      last_k_ = 0;
      last_ = kept_[0];
    }
    if (k < last_k_ || k - last_k_ > kKeepEvery) {
      // Start again from the kept state before k (making any missing ones on the way), or from the
      // start when k is older than every kept state.
      const int64_t newest = kept_first_ + static_cast<int64_t>(kept_.size()) - 1;
      const int64_t want = std::min<int64_t>(k / kKeepEvery, newest);
      if (want >= kept_first_) {
        last_k_ = want * kKeepEvery;
        last_ = kept_[want - kept_first_];
      } else if (k < last_k_) {
        last_k_ = 0;
        last_ = Start();
      }
    }
    while (last_k_ < k) {
      ++last_k_;
      last_ = Step(last_, TargetPose(last_k_ * kStep), kStep);
      if (last_k_ % kKeepEvery == 0 &&
          last_k_ / kKeepEvery == kept_first_ + static_cast<int64_t>(kept_.size())) {
        kept_.push_back(last_);
        if (kept_.size() > kKeptStates) {
          kept_.pop_front();
          ++kept_first_;
        }
      }
    }
    return last_;
  }

  HandPose Step(const HandPose& from, const HandPose& target, double dt) const {
    const double reach = kMaxSpeed * dt;
    HandPose want = target;
    for (double HandPose::*joint : kFingerJoints)
      want.*joint = from.*joint + std::clamp(target.*joint - from.*joint, -reach, reach);
    // A step is a fraction of a degree: where it ends clear, nothing lies on the way.
    if (FingersApart(o_.hand, want)) return want;
    // Blocked: each joint on its own, where that keeps the fingers apart. The fingers stop within a
    // step of touching.
    HandPose p = from;
    p.world_from_hand = target.world_from_hand;
    for (double HandPose::*joint : kFingerJoints) {
      HandPose one = p;
      one.*joint = want.*joint;
      if (FingersApart(o_.hand, one)) p = one;
    }
    return p;
  }

  HandPose TargetPose(double t) const {
    const JointLimits& l = DefaultJointLimits();
    HandPose p;
    p.world_from_hand = rest_;
    switch (o_.kind) {
      case MotionKind::kStatic:
        break;
      case MotionKind::kGrasp: {
        // Thumb and index close and open together (a pinch grasp), depth varying from cycle to
        // cycle.
        const double depth = 0.75 + 0.25 * signals_[0](t);
        auto grasp = [&](double s, double lag) {
          HandPose g = p;
          g.index_mp_flex = 5 + 50 * s + 4 * signals_[1](t);
          g.index_mp_abd = 3 * signals_[2](t);
          g.index_pip = 10 + 65 * s;
          g.thumb_cm_flex = 5 + 35 * depth * lag;
          g.thumb_cm_abd = 40 - 15 * s + 3 * signals_[3](t);
          g.thumb_mp = 10 + 35 * s;
          g.thumb_ip = 5 + 45 * depth * lag;
          return g;
        };
        const double s = depth * (0.5 - 0.5 * std::cos(2 * M_PI * t / period_));
        const double lag = 0.5 - 0.5 * std::cos(2 * M_PI * (t - 0.08) / period_);
        return grasp(s, lag);
      }
      case MotionKind::kIndexRotation: {
        // The index fingertip circles about the MP joint; the thumb rests.
        const double w = 2 * M_PI * t / (period_ * 1.2);
        const double r = 0.85 + 0.15 * signals_[0](t);
        p.index_mp_flex = 35 + 32 * r * std::cos(w);
        p.index_mp_abd = 17 * r * std::sin(w);
        p.index_pip = 25 + 15 * std::cos(w + 0.6) * r;
        p.thumb_cm_flex = 10 + 3 * signals_[1](t);
        p.thumb_cm_abd = 35 + 3 * signals_[2](t);
        p.thumb_mp = 15 + 3 * signals_[3](t);
        p.thumb_ip = 10 + 3 * signals_[4](t);
        break;
      }
      case MotionKind::kFree: {
        // Every joint wanders smoothly within its limits while the whole hand moves and turns.
        p.index_mp_flex = Lerp(l.index_mp_flex, Unit(signals_[0](t)));
        p.index_mp_abd = Lerp(l.index_mp_abd, Unit(signals_[1](t)));
        p.index_pip = Lerp(l.index_pip, Unit(signals_[2](t)));
        p.thumb_cm_flex = Lerp(l.thumb_cm_flex, Unit(signals_[3](t)));
        p.thumb_cm_abd = Lerp(l.thumb_cm_abd, Unit(signals_[4](t)));
        p.thumb_mp = Lerp(l.thumb_mp, Unit(signals_[5](t)));
        p.thumb_ip = Lerp(l.thumb_ip, Unit(signals_[6](t)));
        const Eigen::Vector3d move(wrist_[0](t) * 120, wrist_[1](t) * 70, wrist_[2](t) * 120);
        const Eigen::Matrix3d turn =
            (Eigen::AngleAxisd(35 * kDeg * wrist_[3](t), Eigen::Vector3d::UnitY()) *
             Eigen::AngleAxisd(30 * kDeg * wrist_[4](t), Eigen::Vector3d::UnitX()) *
             Eigen::AngleAxisd(25 * kDeg * wrist_[5](t), Eigen::Vector3d::UnitZ()))
                .toRotationMatrix();
        // Turn about the middle of the hand, not the wrist, so the hand stays in the volume.
        const Eigen::Vector3d pivot = rest_.translation() + Eigen::Vector3d(75, 0, 0);
        p.world_from_hand.linear() = turn;
        p.world_from_hand.translation() = pivot + move + turn * (rest_.translation() - pivot);
        break;
      }
      default:
        break;
    }
    return p;
  }

  MotionOptions o_;
  std::mt19937_64 rng_;
  std::array<SmoothSignal, 8> signals_;
  std::array<SmoothSignal, 6> wrist_;
  Eigen::Isometry3d rest_;
  StrayPaths strays_;
  double period_ = 2.5;
  mutable std::mutex mu_;
  mutable std::deque<HandPose> kept_;  // the state every kKeepEvery steps, the newest ones
  mutable int64_t kept_first_ = 0;  // kept_[i] is the state after (kept_first_ + i) · kKeepEvery
  mutable int64_t last_k_ = 0;
  mutable HandPose last_;
};

// A wand waved through the whole volume in all orientations.
class WandMotion : public Motion {
 public:
  explicit WandMotion(const MotionOptions& o) : o_(o), rng_(o.seed * 0x9E3779B97F4A7C15ull + 29) {
    for (auto& s : pos_) s = SmoothSignal(rng_, 0.05, 0.3);
    for (auto& s : dir_) s = SmoothSignal(rng_, 0.05, 0.25);
    strays_ = MakeStrays(rng_, o);
  }
  Scene At(double t) const override {
    const double length = o_.wand.positions_mm.back() - o_.wand.positions_mm.front();
    Eigen::Vector3d dir(dir_[0](t), dir_[1](t), dir_[2](t));
    if (dir.norm() < 1e-3) dir = Eigen::Vector3d::UnitX();
    dir.normalize();
    // Keep the whole wand inside the volume: its centre moves in a box shrunk by half its length.
    const Eigen::Vector3d room = (o_.volume.half_size.array() - 0.5 * length).max(20.0).matrix();
    const Eigen::Vector3d centre =
        o_.volume.centre + Eigen::Vector3d(pos_[0](t), pos_[1](t), pos_[2](t)).cwiseProduct(room);
    const double mid = 0.5 * (o_.wand.positions_mm.front() + o_.wand.positions_mm.back());
    Scene scene;
    for (size_t i = 0; i < o_.wand.positions_mm.size(); ++i)
      scene.markers.push_back(
          {"W" + std::to_string(i + 1), centre + (o_.wand.positions_mm[i] - mid) * dir, 2.5});
    strays_.Add(t, &scene);
    return scene;
  }

 private:
  MotionOptions o_;
  std::mt19937_64 rng_;
  std::array<SmoothSignal, 3> pos_, dir_;
  StrayPaths strays_;
};

// An L-frame lying on the floor; it defines the world frame.
class LFrameMotion : public Motion {
 public:
  explicit LFrameMotion(const MotionOptions& o) : o_(o), rng_(o.seed * 0x9E3779B97F4A7C15ull + 31) {
    strays_ = MakeStrays(rng_, o);
  }
  Scene At(double t) const override {
    Scene scene;
    for (size_t i = 0; i < o_.lframe.markers.size(); ++i)
      scene.markers.push_back({"L" + std::to_string(i + 1), o_.lframe.markers[i], 2.5});
    strays_.Add(t, &scene);
    return scene;
  }

 private:
  MotionOptions o_;
  std::mt19937_64 rng_;
  StrayPaths strays_;
};

}  // namespace

SmoothSignal::SmoothSignal(std::mt19937_64& rng, double min_hz, double max_hz, int terms) {
  std::uniform_real_distribution<double> f(min_hz, max_hz), ph(0, 2 * M_PI), a(0.5, 1.0);
  norm_ = 0;
  for (int i = 0; i < terms; ++i) {
    amp_.push_back(a(rng));
    freq_.push_back(f(rng));
    phase_.push_back(ph(rng));
    norm_ += amp_.back();
  }
}

double SmoothSignal::operator()(double t) const {
  double v = 0;
  for (size_t i = 0; i < amp_.size(); ++i)
    v += amp_[i] * std::sin(2 * M_PI * freq_[i] * t + phase_[i]);
  return amp_.empty() ? 0.0 : v / norm_;
}

MotionKind ParseMotion(const std::string& name) {
  if (name == "grasp") return MotionKind::kGrasp;
  if (name == "index-rotation") return MotionKind::kIndexRotation;
  if (name == "free") return MotionKind::kFree;
  if (name == "static") return MotionKind::kStatic;
  if (name == "wand") return MotionKind::kWand;
  if (name == "lframe") return MotionKind::kLFrame;
  throw InputError("unknown motion '" + name +
                   "' (expected grasp, index-rotation, free, static, wand or lframe)");
}

std::string MotionName(MotionKind kind) {
  switch (kind) {
    case MotionKind::kGrasp:
      return "grasp";
    case MotionKind::kIndexRotation:
      return "index-rotation";
    case MotionKind::kFree:
      return "free";
    case MotionKind::kStatic:
      return "static";
    case MotionKind::kWand:
      return "wand";
    case MotionKind::kLFrame:
      return "lframe";
  }
  return "?";
}

bool IsHandMotion(MotionKind kind) {
  return kind != MotionKind::kWand && kind != MotionKind::kLFrame;
}

std::unique_ptr<Motion> MakeMotion(const MotionOptions& o) {
  switch (o.kind) {
    case MotionKind::kWand:
      return std::make_unique<WandMotion>(o);
    case MotionKind::kLFrame:
      return std::make_unique<LFrameMotion>(o);
    default:
      return std::make_unique<HandMotion>(o);
  }
}

}  // namespace yubi

#include "sim/hand.h"

#include <algorithm>
#include <cmath>

namespace yubi {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Matrix3d Rx(double deg) {
  return Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
Eigen::Matrix3d Ry(double deg) {
  return Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d Rz(double deg) {
  return Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// The back-of-finger direction halfway between two segment frames: where the skin over a joint
// faces when the joint bends.
Eigen::Vector3d DorsalBisector(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Quaterniond qa(a), qb(b);
  return (qa.slerp(0.5, qb).toRotationMatrix().col(1)).normalized();
}

bool In(double v, const double (&r)[2]) { return v >= r[0] - 1e-9 && v <= r[1] + 1e-9; }

}  // namespace

double SegmentSegmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                              const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  if (a <= 1e-12 && e <= 1e-12) return r.norm();
  if (a <= 1e-12) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-12) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 1e-12 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

const std::array<std::string, kHandMarkers>& HandMarkerLabels() {
  static const std::array<std::string, kHandMarkers> labels = {"J1", "J2", "J3", "J4", "J5",
                                                               "J6", "J7", "J8", "J9"};
  return labels;
}

const JointLimits& DefaultJointLimits() {
  static const JointLimits limits;
  return limits;
}

bool HandPose::WithinLimits(const JointLimits& l) const {
  return In(index_mp_flex, l.index_mp_flex) && In(index_mp_abd, l.index_mp_abd) &&
         In(index_pip, l.index_pip) && In(index_dip(), l.index_dip) &&
         In(thumb_cm_flex, l.thumb_cm_flex) && In(thumb_cm_abd, l.thumb_cm_abd) &&
         In(thumb_mp, l.thumb_mp) && In(thumb_ip, l.thumb_ip);
}

HandParams HandParams::FromYaml(const YamlNode& n) {
  n.CheckKeys({"name", "index_metacarpal", "index_proximal", "index_middle", "index_distal",
               "thumb_cm_offset", "thumb_metacarpal", "thumb_proximal", "thumb_distal",
               "finger_thickness_scale", "marker_diameter"});
  HandParams p;
  p.index_metacarpal = n.Get("index_metacarpal", p.index_metacarpal, 30, 120);
  p.index_proximal = n.Get("index_proximal", p.index_proximal, 15, 70);
  p.index_middle = n.Get("index_middle", p.index_middle, 8, 45);
  p.index_distal = n.Get("index_distal", p.index_distal, 8, 40);
  if (n.Has("thumb_cm_offset")) {
    const auto v = n["thumb_cm_offset"].AsDoubles(3);
    p.thumb_cm_offset = {v[0], v[1], v[2]};
  }
  p.thumb_metacarpal = n.Get("thumb_metacarpal", p.thumb_metacarpal, 20, 80);
  p.thumb_proximal = n.Get("thumb_proximal", p.thumb_proximal, 12, 60);
  p.thumb_distal = n.Get("thumb_distal", p.thumb_distal, 10, 50);
  p.finger_thickness_scale = n.Get("finger_thickness_scale", 1.0, 0.5, 2.0);
  for (double& s : p.skin) s *= p.finger_thickness_scale;
  p.marker_radius = n.Get("marker_diameter", 5.0, 1.0, 30.0) / 2;
  return p;
}

HandState ComputeHand(const HandParams& p, const HandPose& pose) {
  const Eigen::Matrix3d hand = pose.world_from_hand.linear();
  const Eigen::Vector3d wrist = pose.world_from_hand.translation();
  HandState s;
  const double k = p.finger_thickness_scale;

  // Index: the metacarpal leans 8° toward the thumb; MP flexes (about z) and abducts (about y).
  const Eigen::Matrix3d f_meta = hand * Ry(8.0);
  const Eigen::Matrix3d f_prox = f_meta * Ry(pose.index_mp_abd) * Rz(-pose.index_mp_flex);
  const Eigen::Matrix3d f_mid = f_prox * Rz(-pose.index_pip);
  const Eigen::Matrix3d f_dist = f_mid * Rz(-pose.index_dip());
  const Eigen::Vector3d mp = wrist + p.index_metacarpal * f_meta.col(0);
  const Eigen::Vector3d pip = mp + p.index_proximal * f_prox.col(0);
  const Eigen::Vector3d dip = pip + p.index_middle * f_mid.col(0);
  const Eigen::Vector3d tip = dip + p.index_distal * f_dist.col(0);

  // Thumb: its metacarpal points distally, toward the thumb side and the palm, turned about its own
  // axis so that it flexes across the palm. CM has two degrees of freedom; MP and IP flex.
  const Eigen::Matrix3d f_tbase = hand * Ry(50.0) * Rz(-15.0) * Rx(-55.0);
  const Eigen::Matrix3d f_tmeta = f_tbase * Ry(-pose.thumb_cm_abd + 35.0) * Rz(-pose.thumb_cm_flex);
  const Eigen::Matrix3d f_tprox = f_tmeta * Rz(-pose.thumb_mp);
  const Eigen::Matrix3d f_tdist = f_tprox * Rz(-pose.thumb_ip);
  const Eigen::Vector3d cm = wrist + hand * p.thumb_cm_offset;
  const Eigen::Vector3d tmp = cm + p.thumb_metacarpal * f_tmeta.col(0);
  const Eigen::Vector3d tip_joint = tmp + p.thumb_proximal * f_tprox.col(0);
  const Eigen::Vector3d ttip = tip_joint + p.thumb_distal * f_tdist.col(0);

  s.joints = {tip, dip, pip, mp, cm, wrist, tmp, tip_joint, ttip};
  // Skin normals over each joint (the marker's direction from the joint centre).
  const std::array<Eigen::Vector3d, kHandMarkers> normal = {
      f_dist.col(1),                     // J1 fingertip: on the nail
      DorsalBisector(f_mid, f_dist),     // J2 DIP
      DorsalBisector(f_prox, f_mid),     // J3 PIP
      DorsalBisector(f_meta, f_prox),    // J4 MP knuckle
      DorsalBisector(hand, f_tmeta),     // J5 thumb CM
      hand.col(1),                       // J6 wrist
      DorsalBisector(f_tmeta, f_tprox),  // J7 thumb MP
      DorsalBisector(f_tprox, f_tdist),  // J8 thumb IP
      f_tdist.col(1)};                   // J9 thumb tip: on the nail
  for (int i = 0; i < kHandMarkers; ++i)
    s.markers[i] = s.joints[i] + (p.skin[i] + p.marker_radius) * normal[i];

  // Capsules stay 0.5 mm inside the skin heights of both their ends.
  auto cap = [&](int a, int b, double r) {
    const double limit = std::min(p.skin[a], p.skin[b]) - 0.5;
    s.capsules.push_back({s.joints[a], s.joints[b], std::min(r * k, limit)});
  };
  cap(5, 3, 11.0);  // index metacarpal (palm)
  cap(3, 2, 9.0);   // index proximal phalanx
  cap(2, 1, 7.5);   // index middle phalanx
  cap(1, 0, 6.5);   // index distal phalanx
  cap(5, 4, 11.5);  // wrist to thumb CM (palm)
  cap(4, 6, 10.0);  // thumb metacarpal
  cap(6, 7, 9.0);   // thumb proximal phalanx
  cap(7, 8, 7.0);   // thumb distal phalanx
  return s;
}

double FingerPenetration(const HandState& s, double marker_radius) {
  // The index finger's phalanges and markers J1–J3 against the thumb's and J7–J9. The metacarpals
  // meet in the palm, where their capsules overlap by construction.
  constexpr int kIndexCapsules[] = {1, 2, 3}, kThumbCapsules[] = {6, 7};
  constexpr int kIndexMarkers[] = {0, 1, 2}, kThumbMarkers[] = {6, 7, 8};
  auto capsule_depth = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r, int cap) {
    const Capsule& c = s.capsules[cap];
    return r + c.radius - SegmentSegmentDistance(a, b, c.a, c.b);
  };
  double depth = -1e9;
  for (int i : kIndexCapsules)
    for (int j : kThumbCapsules)
      depth =
          std::max(depth, capsule_depth(s.capsules[i].a, s.capsules[i].b, s.capsules[i].radius, j));
  for (int m : kIndexMarkers) {
    for (int j : kThumbCapsules)
      depth = std::max(depth, capsule_depth(s.markers[m], s.markers[m], marker_radius, j));
    for (int n : kThumbMarkers)
      depth = std::max(depth, 2 * marker_radius - (s.markers[m] - s.markers[n]).norm());
  }
  for (int m : kThumbMarkers)
    for (int i : kIndexCapsules)
      depth = std::max(depth, capsule_depth(s.markers[m], s.markers[m], marker_radius, i));
  return depth;
}

bool FingersApart(const HandParams& params, const HandPose& pose) {
  return FingerPenetration(ComputeHand(params, pose), params.marker_radius) <= 0;
}

namespace {

HandPose Blend(const HandPose& a, const HandPose& b, double t) {
  HandPose p = b;
  for (double HandPose::*joint : kFingerJoints) p.*joint = a.*joint + t * (b.*joint - a.*joint);
  return p;
}

}  // namespace

HandPose StopAtContact(const HandParams& params, const HandPose& open, const HandPose& target) {
  auto apart = [&](double t) { return FingersApart(params, Blend(open, target, t)); };
  // The first contact on the way from the open pose: a walk, then bisection. The walk goes all the
  // way even when the target itself is clear, so that fingers that would pass through each other
  // on the way stop instead of jumping across.
  constexpr int kSteps = 4;
  // The start may touch (a pose this returned before, moved with the wrist: rounding).
  if (FingerPenetration(ComputeHand(params, open), params.marker_radius) > 1e-6) return open;
  double lo = 0, hi = 1;
  for (int k = 1; k <= kSteps; ++k) {
    const double t = double(k) / kSteps;
    if (!apart(t)) {
      hi = t;
      break;
    }
    lo = t;
  }
  if (lo == 1.0) return target;
  for (int it = 0; it < 12; ++it) {
    const double mid = 0.5 * (lo + hi);
    (apart(mid) ? lo : hi) = mid;
  }
  return Blend(open, target, lo);
}

}  // namespace yubi

#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <array>
#include <bitset>
#include <memory>
#include <string>
#include <vector>

#include "model/features.h"
#include "tracking/markers_csv.h"
#include "util/yaml.h"

namespace yubi {

// The paper's linear multiple-regression model (equations 1–3, table 1): the x, y, z of joints
// J2, J3, J4, J5, J7, J8 from the 12 fingertip features (model/features.h) and a constant:
//   x̂_i = a_1i x1 + a_2i y1 + … + a_12i θyz9 + a_13i        (ŷ_i with b, ẑ_i with c)
// Inputs and outputs are in the model frame (mm, degrees); estimates are returned in the world
// frame.

inline constexpr int kNumOutputJoints = 6;
// The estimated joints in the paper's numbering.
inline constexpr std::array<int, kNumOutputJoints> kOutputJoints = {2, 3, 4, 5, 7, 8};
inline constexpr int kNumOutputs = 3 * kNumOutputJoints;  // 18
inline constexpr int kNumCoefficients = kNumInputs + 1;   // k1..k12 and the constant k13

// Row coord·6 + slot holds coordinate coord (0: x, table 1's a; 1: y, b; 2: z, c) of joint
// kOutputJoints[slot], which is table 1's row order; column k − 1 holds k = 1..13.
using CoefficientMatrix = Eigen::Matrix<double, kNumOutputs, kNumCoefficients>;
using OutputVector = Eigen::Matrix<double, kNumOutputs, 1>;

constexpr int OutputRow(int coord, int slot) { return coord * kNumOutputJoints + slot; }

// A model of degree d > 1 adds to the linear map the products of 2 to d of each fingertip's own
// position coordinates in the model frame (index x1, y1, z1; thumb x9, y9, z9), in units of 100 mm
// so that every term is of order 1: u = x / 100. A finger's joints are a curved function of its
// tip's place (the finger's links turn as it flexes), which a linear map can follow only near one
// pose. For each fingertip in turn (index, then thumb) and each degree 2..d, every product of that
// many of its three coordinates, without repeats, in order: x1^2, x1*y1, x1*z1, y1^2, y1*z1, z1^2,
// x1^3, x1^2*y1, ... Degree 1 is the paper's model.
inline constexpr int kMaxDegree = 4;
// 0 for degree 1; 12, 32 and 62 for degrees 2, 3 and 4.
int NumPolynomialTerms(int degree);
inline constexpr int kMaxPolynomialTerms = 62;
// Fixed capacity, so that the real-time path does not allocate.
using PolynomialVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxPolynomialTerms, 1>;
using PolynomialMatrix =
    Eigen::Matrix<double, kNumOutputs, Eigen::Dynamic, 0, kNumOutputs, kMaxPolynomialTerms>;
// The terms' names in order ("x1^2", "x1*y1", ..., "z9^4").
std::vector<std::string> PolynomialTermNames(int degree);
// The terms of `inputs` (positions at input places 0..2 and 6..8); out gets NumPolynomialTerms.
void PolynomialTerms(int degree, const InputVector& inputs, PolynomialVector* out);
// The slot 0..5 of joint number 2, 3, 4, 5, 7 or 8; -1 for other numbers.
int OutputSlot(int joint_number);
// Names used in tables (as in the paper's table 2 CSV): index_dip, index_pip, index_mp, thumb_cm,
// thumb_mp, thumb_ip.
const char* OutputJointName(int slot);
// 'x', 'y', 'z' for coord 0, 1, 2.
inline char CoordName(int coord) { return static_cast<char>('x' + coord); }

// The outputs (bit = row of CoefficientMatrix) whose model-frame value the frame's definition
// fixes, so that they are constant by construction and say nothing about the model: in the hand
// frame J4's y and z (J4 lies on the x axis) and J5's z (J5 lies in the xy plane); none in the
// world and wrist frames.
std::bitset<kNumOutputs> FrameDefinedOutputs(ModelFrame f);
// The output joints' slots whose markers define the frame (hand: J4, J5): their world-frame
// estimates are built on their own measured positions, so a world-frame comparison with those
// measurements is not a test of the model.
std::bitset<kNumOutputJoints> FrameMarkerOutputs(ModelFrame f);

struct JointEstimate {
  bool ok = false;
  const char* reason = "not computed";  // why not ok (static text); "" when ok
  // World frame, mm: J2, J3, J4, J5, J7, J8 (slot order). All NaN when not ok, so a caller that
  // ignores `ok` cannot draw plausible-looking garbage.
  std::array<Eigen::Vector3d, kNumOutputJoints> joints;
  // The inputs as the model used them: model frame, angles wrapped around angle_center_deg (or the
  // unit direction components for unit_vector).
  InputVector inputs = InputVector::Zero();
  // True when the model's fallback (without J2 and J8) gave the estimate because a direction marker
  // (J2 or J8) was missing.
  bool fallback = false;

  JointEstimate();
  // Position of joint number 2..8 (one of kOutputJoints).
  const Eigen::Vector3d& joint(int joint_number) const { return joints[OutputSlot(joint_number)]; }
};

// A YAML tree with value semantics. yaml-cpp's Node is a reference: assigning to one writes through
// to every copy, so a plain Node member would let one model's copy change another's. Copies here
// are deep.
class YamlTree {
 public:
  YamlTree() = default;
  explicit YamlTree(const YAML::Node& node) : node_(YAML::Clone(node)) {}
  YamlTree(const YamlTree& other) : node_(YAML::Clone(other.node_)) {}
  YamlTree& operator=(const YamlTree& other) {
    if (this != &other) node_.reset(YAML::Clone(other.node_));
    return *this;
  }
  bool empty() const { return !node_.IsDefined() || node_.IsNull(); }
  YAML::Node& node() { return node_; }
  const YAML::Node& node() const { return node_; }

 private:
  YAML::Node node_;
};

// Model file (YAML), the paper's layout:
//   format: yubi.model/1
//   description: free text                  # optional
//   frame: world                            # world | wrist | hand (model/features.h)
//   angle_convention: atan2                 # atan2 | atan2_swapped | unit_vector
//   inputs: [x1, y1, z1, txy1, txz1, tyz1, x9, y9, z9, txy9, txz9, tyz9]   # optional; checked
//   angle_center_deg: [0, 0, 0, 0, 0, 0]    # optional, see below; not with unit_vector
//   coefficients:
//     a: {2: [k1, ..., k13], 3: [...], 4: [...], 5: [...], 7: [...], 8: [...]}   # x
//     b: {...}                                                                    # y
//     c: {...}                                                                    # z
//   degree: 3                               # optional, 1 (the paper's linear model) to 4
//   polynomial:                             # degree > 1 only: the higher terms' coefficients
//     terms: [x1^2, x1*y1, ...]             # optional; checked (PolynomialTermNames)
//     a: {2: [one per term], ...}           # as coefficients: x
//     b: {...}                              # y
//     c: {...}                              # z
//   fit: {...}                              # optional: how it was fitted (free-form map)
//   fallback: {frame: hand, angle_convention: none, coefficients: {...}}   # optional, see below
// `fallback` is a second model of the same layout (its `format` may be left out, it has no
// fallback of its own) used for a frame whose markers the main model lacks but the fallback's
// are there: a model without J2 and J8 (angle_convention base_unit_vector or none) fills the joints
// while J2 or J8 is hidden, and gives them every frame with the reduced marker set. With
// angle_convention none the direction places of every row (k4..k6, k10..k12) are 0. With
// angle_convention unit_vector the table keeps its layout, but k4..k6 and k10..k12 multiply the
// unit distal direction's components and `inputs` reads
//   [x1, y1, z1, dx1, dy1, dz1, x9, y9, z9, dx9, dy9, dz9];
// with base_unit_vector they multiply the unit directions J4→J1 and J5→J9 (bx1 … bz9).
class RegressionModel {
 public:
  ModelFrame frame = ModelFrame::kWorld;
  AngleConvention angle_convention = AngleConvention::kAtan2;
  CoefficientMatrix coefficients = CoefficientMatrix::Zero();
  // 1: the paper's linear model. 2..kMaxDegree: `polynomial` (kNumOutputs × NumPolynomialTerms)
  // multiplies the terms of the fingertip positions (PolynomialTerms) and adds to the linear map.
  int degree = 1;
  PolynomialMatrix polynomial;
  // Each angle input (txy1, txz1, tyz1, txy9, txz9, tyz9) is wrapped into (c − 180, c + 180] before
  // use. All 0 (the paper's model) means the plain atan2 range; a fit sets c to the circular mean
  // of its data, so a motion around ±180° stays continuous without any per-session state. Unused
  // (all 0) with unit_vector.
  std::array<double, kNumAngles> angle_center_deg{};
  std::string description;
  YamlTree fit_info;  // the optional `fit` map (how the model was made); empty when absent
  // Used by Apply when this model's inputs are missing and the fallback's are present.
  std::shared_ptr<const RegressionModel> fallback;

  // Coefficient k (1..13) of coordinate coord ('x', 'y', 'z') of joint number 2..8.
  double& at(char coord, int joint_number, int k);
  double at(char coord, int joint_number, int k) const;

  // Reads a model; every problem (missing joint or coefficient, wrong count, NaN or inf — ".nan",
  // ".inf" or "nan" is "expected a finite number" —, unknown frame, convention or key, inputs that
  // do not match the convention) throws InputError naming the file, line and key.
  static RegressionModel FromYaml(const YamlNode& node) { return FromYaml(node, false); }
  static RegressionModel Load(const std::string& path);
  // Writes the format above; numbers in their shortest exact form, so Load(Save(m)) == m.
  std::string ToYamlString() const;
  void Save(const std::string& path) const;  // throws InputError when the file cannot be written

  // The estimate for one frame of labelled world-frame markers. A missing input marker (J1, J2, J8,
  // J9, and J6 / J4 J5 J6 for the wrist / hand frames) or degenerate geometry gives ok = false with
  // the reason. Real-time path: no allocation, stateless, about a microsecond.
  void Apply(const LabelledMarkers& markers, JointEstimate* out) const;
  JointEstimate Apply(const LabelledMarkers& markers) const;

  // The map alone: model-frame outputs (row order of CoefficientMatrix) from model-frame inputs,
  // taken as given (no wrapping); the linear part and, for degree > 1, the polynomial terms.
  OutputVector Predict(const InputVector& inputs) const {
    OutputVector y = coefficients.leftCols<kNumInputs>() * inputs + coefficients.col(kNumInputs);
    if (degree > 1) {
      PolynomialVector terms;
      PolynomialTerms(degree, inputs, &terms);
      y.noalias() += polynomial * terms;
    }
    return y;
  }

  FeatureOptions feature_options() const { return FeatureOptions{frame, angle_convention}; }
  // The markers this model's inputs need (InputMarkers), and those with which it or its fallback
  // can give an estimate.
  std::bitset<kNumJoints> input_markers() const { return InputMarkers(frame, angle_convention); }
  std::bitset<kNumJoints> minimal_markers() const {
    return fallback ? input_markers() & fallback->input_markers() : input_markers();
  }
  // Wraps the angle inputs of `inputs` around angle_center_deg; does nothing for unit_vector.
  void WrapAngles(InputVector* inputs) const;

 private:
  static RegressionModel FromYaml(const YamlNode& node, bool nested);
  void Emit(YAML::Emitter& out, bool nested) const;
  void ApplyOwn(const LabelledMarkers& markers, JointEstimate* out) const;
};

// Shortest decimal text that reads back as exactly `v` ("0.63", "-8.24", "1e-07").
std::string ShortestDouble(double v);
// "J1, J4, J5" for the set bits (bit i: J(i+1)).
std::string MarkerList(const std::bitset<kNumJoints>& b);

}  // namespace yubi

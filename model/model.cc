#include "model/model.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <vector>

#include "util/error.h"
#include "util/file.h"

namespace yubi {
namespace {

constexpr const char* kFormat = "yubi.model/1";
constexpr const char* kOutputJointNames[kNumOutputJoints] = {"index_dip", "index_pip", "index_mp",
                                                             "thumb_cm",  "thumb_mp",  "thumb_ip"};
constexpr const char* kCoordKeys[3] = {"a", "b", "c"};

int CoordIndex(char coord) {
  switch (coord) {
    case 'x':
    case 'a':
      return 0;
    case 'y':
    case 'b':
      return 1;
    case 'z':
    case 'c':
      return 2;
  }
  return -1;
}

int CheckedRow(char coord, int joint_number, int k) {
  const int c = CoordIndex(coord);
  const int slot = OutputSlot(joint_number);
  if (c < 0 || slot < 0 || k < 1 || k > kNumCoefficients)
    throw std::out_of_range("RegressionModel::at: no coefficient " + std::string(1, coord) +
                            std::to_string(joint_number) + " k" + std::to_string(k));
  return OutputRow(c, slot);
}

// A finite number from a YAML scalar. YAML writes NaN and infinity as .nan and .inf, which the
// plain number reader reports as "expected a number"; they are numbers, just not usable ones.
double FiniteDouble(const YamlNode& node, double min = -std::numeric_limits<double>::infinity(),
                    double max = std::numeric_limits<double>::infinity()) {
  if (node.IsScalar()) {
    std::string t = node.raw().Scalar();
    for (char& ch : t) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (!t.empty() && (t[0] == '+' || t[0] == '-')) t.erase(0, 1);
    if (t == ".nan" || t == "nan" || t == ".inf" || t == "inf" || t == "infinity")
      node.Fail("expected a finite number, got '" + node.raw().Scalar() + "'");
  }
  return node.AsDouble(min, max);
}

std::string JoinNames(const std::array<const char*, kNumInputs>& names) {
  std::string out;
  for (const char* n : names) out += (out.empty() ? "" : ", ") + std::string(n);
  return out;
}

void EmitDoubles(YAML::Emitter& out, const double* v, int n) {
  out << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < n; ++i) out << ShortestDouble(v[i]);
  out << YAML::EndSeq;
}

}  // namespace

int OutputSlot(int joint_number) {
  for (int s = 0; s < kNumOutputJoints; ++s)
    if (kOutputJoints[s] == joint_number) return s;
  return -1;
}

std::bitset<kNumOutputs> FrameDefinedOutputs(ModelFrame f) {
  std::bitset<kNumOutputs> b;
  if (f == ModelFrame::kHand) {
    b.set(OutputRow(1, OutputSlot(4)));  // J4 y
    b.set(OutputRow(2, OutputSlot(4)));  // J4 z
    b.set(OutputRow(2, OutputSlot(5)));  // J5 z
  }
  return b;
}

std::bitset<kNumOutputJoints> FrameMarkerOutputs(ModelFrame f) {
  std::bitset<kNumOutputJoints> b;
  const std::bitset<kNumJoints> markers = FrameMarkers(f);
  for (int s = 0; s < kNumOutputJoints; ++s) b.set(s, markers.test(kOutputJoints[s] - 1));
  return b;
}

const char* OutputJointName(int slot) {
  return slot >= 0 && slot < kNumOutputJoints ? kOutputJointNames[slot] : "?";
}

std::string ShortestDouble(double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

JointEstimate::JointEstimate() {
  joints.fill(Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
}

double& RegressionModel::at(char coord, int joint_number, int k) {
  return coefficients(CheckedRow(coord, joint_number, k), k - 1);
}

double RegressionModel::at(char coord, int joint_number, int k) const {
  return coefficients(CheckedRow(coord, joint_number, k), k - 1);
}

RegressionModel RegressionModel::FromYaml(const YamlNode& node, bool nested) {
  node.RequireMap();
  if (nested) {
    node.CheckKeys({"format", "description", "frame", "angle_convention", "inputs",
                    "angle_center_deg", "coefficients", "fit"});
  } else {
    node.CheckKeys({"format", "description", "frame", "angle_convention", "inputs",
                    "angle_center_deg", "coefficients", "fit", "fallback"});
  }
  if (!nested || node.Has("format")) {
    const std::string format = node["format"].AsString();
    if (format != kFormat)
      node["format"].Fail("unsupported format '" + format + "' (expected " + kFormat + ")");
  }

  RegressionModel m;
  m.description = node.Get("description", std::string());
  const YamlNode frame = node["frame"];
  if (!ParseModelFrame(frame.AsString(), &m.frame))
    frame.Fail("unknown model frame '" + frame.AsString() +
               "' (expected one of: " + ModelFrameNames() + ")");
  const YamlNode conv = node["angle_convention"];
  if (!ParseAngleConvention(conv.AsString(), &m.angle_convention))
    conv.Fail("unknown angle convention '" + conv.AsString() +
              "' (expected one of: " + AngleConventionNames() + ")");

  if (node.Has("inputs")) {
    // The file names its inputs so that a reader can tell the layout; the paper's order, with the
    // direction inputs the convention's.
    const YamlNode inputs = node["inputs"];
    const auto& names = InputNames(m.angle_convention);
    inputs.RequireSequence(kNumInputs);
    for (int i = 0; i < kNumInputs; ++i) {
      if (inputs[i].AsString() != names[i])
        inputs[i].Fail("expected '" + std::string(names[i]) + "' (with angle_convention " +
                       AngleConventionName(m.angle_convention) +
                       " the inputs are, in order: " + JoinNames(names) + ")");
    }
  }
  if (node.Has("angle_center_deg")) {
    const YamlNode centers = node["angle_center_deg"];
    if (!IsAngular(m.angle_convention))
      centers.Fail(std::string("angle_convention ") + AngleConventionName(m.angle_convention) +
                   " has no angles to centre; remove angle_center_deg");
    centers.RequireSequence(kNumAngles);
    for (int i = 0; i < kNumAngles; ++i)
      m.angle_center_deg[i] = FiniteDouble(centers[i], -540, 540);
  }

  const YamlNode coeffs = node["coefficients"];
  coeffs.CheckKeys({"a", "b", "c"});
  for (int c = 0; c < 3; ++c) {
    const YamlNode table = coeffs[kCoordKeys[c]];
    table.CheckKeys({"2", "3", "4", "5", "7", "8"});
    for (int s = 0; s < kNumOutputJoints; ++s) {
      const YamlNode row = table[std::to_string(kOutputJoints[s])];
      // 13 values (k1..k12 and the constant), every one a finite number.
      row.RequireSequence(kNumCoefficients);
      for (int i = 0; i < kNumCoefficients; ++i)
        m.coefficients(OutputRow(c, s), i) = FiniteDouble(row[static_cast<size_t>(i)]);
      const std::bitset<kNumInputs> used = UsedInputs(m.angle_convention);
      for (int i = 0; i < kNumInputs; ++i) {
        if (!used.test(i) && m.coefficients(OutputRow(c, s), i) != 0.0)
          row[static_cast<size_t>(i)].Fail("angle_convention none has no direction inputs: k" +
                                           std::to_string(i + 1) + " must be 0");
      }
    }
  }

  if (node.Has("fit")) {
    node["fit"].RequireMap();
    m.fit_info = YamlTree(node["fit"].raw());
  }
  if (node.Has("fallback")) {
    const YamlNode fb = node["fallback"];
    auto f = std::make_shared<RegressionModel>(FromYaml(fb, true));
    // A fallback serves frames the main model cannot take: it must need fewer markers.
    if ((f->input_markers() & ~m.input_markers()).any() || f->input_markers() == m.input_markers())
      fb.Fail("the fallback must need a subset of the main model's markers (it needs " +
              MarkerList(f->input_markers()) + "; the main model " + MarkerList(m.input_markers()) +
              ")");
    m.fallback = std::move(f);
  }
  return m;
}

std::string MarkerList(const std::bitset<kNumJoints>& b) {
  std::string out;
  for (int j = 0; j < kNumJoints; ++j)
    if (b.test(j)) out += (out.empty() ? "" : ", ") + std::string(JointLabel(j));
  return out;
}

RegressionModel RegressionModel::Load(const std::string& path) {
  return FromYaml(YamlNode::LoadFile(path));
}

std::string RegressionModel::ToYamlString() const {
  YAML::Emitter out;
  Emit(out, false);
  if (!out.good()) throw std::runtime_error("model YAML: " + out.GetLastError());
  return "# yubi regression model: x_i = sum_k a[i][k] * input_k + a[i][13] (y with b, z with "
         "c)\n" +
         std::string(out.c_str()) + "\n";
}

void RegressionModel::Emit(YAML::Emitter& out, bool nested) const {
  out << YAML::BeginMap;
  if (!nested) out << YAML::Key << "format" << YAML::Value << kFormat;
  if (!description.empty()) out << YAML::Key << "description" << YAML::Value << description;
  out << YAML::Key << "frame" << YAML::Value << ModelFrameName(frame);
  out << YAML::Key << "angle_convention" << YAML::Value << AngleConventionName(angle_convention);
  out << YAML::Key << "inputs" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const char* name : InputNames(angle_convention)) out << name;
  out << YAML::EndSeq;
  bool centered = false;
  for (double c : angle_center_deg) centered = centered || c != 0.0;
  centered = centered && IsAngular(angle_convention);
  if (centered) {
    out << YAML::Key << "angle_center_deg" << YAML::Value;
    EmitDoubles(out, angle_center_deg.data(), kNumAngles);
  }
  out << YAML::Key << "coefficients" << YAML::Value << YAML::BeginMap;
  for (int c = 0; c < 3; ++c) {
    out << YAML::Key << kCoordKeys[c] << YAML::Value << YAML::BeginMap;
    for (int s = 0; s < kNumOutputJoints; ++s) {
      double k[kNumCoefficients];
      for (int i = 0; i < kNumCoefficients; ++i) k[i] = coefficients(OutputRow(c, s), i);
      out << YAML::Key << kOutputJoints[s] << YAML::Value;
      EmitDoubles(out, k, kNumCoefficients);
    }
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  if (!fit_info.empty()) out << YAML::Key << "fit" << YAML::Value << fit_info.node();
  if (fallback && !nested) {
    out << YAML::Key << "fallback" << YAML::Value;
    fallback->Emit(out, true);
  }
  out << YAML::EndMap;
}

void RegressionModel::Save(const std::string& path) const {
  const std::string text = ToYamlString();
  WriteFileAtomically(path, text);  // a failed write never leaves half a model
}

void RegressionModel::WrapAngles(InputVector* inputs) const {
  if (!IsAngular(angle_convention)) return;
  for (int i = 0; i < kNumAngles; ++i) {
    double& a = (*inputs)[kAngleInputs[i]];
    a = WrapDegrees(a, angle_center_deg[i]);
  }
}

void RegressionModel::Apply(const LabelledMarkers& markers, JointEstimate* out) const {
  ApplyOwn(markers, out);
  out->fallback = false;
  if (out->ok || !fallback) return;
  // The main model's reason stays when the fallback cannot help either.
  const char* why = out->reason;
  fallback->ApplyOwn(markers, out);
  out->fallback = out->ok;
  if (!out->ok) out->reason = why;
}

void RegressionModel::ApplyOwn(const LabelledMarkers& markers, JointEstimate* out) const {
  Features f;
  const char* why = "";
  if (!ComputeFeatures(feature_options(), markers, &f, &why)) {
    out->ok = false;
    out->reason = why;
    out->joints.fill(Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
    out->inputs = f.inputs;
    return;
  }
  WrapAngles(&f.inputs);
  const OutputVector y = Predict(f.inputs);
  if (frame == ModelFrame::kWorld) {
    for (int s = 0; s < kNumOutputJoints; ++s)
      out->joints[s] = Eigen::Vector3d(y[OutputRow(0, s)], y[OutputRow(1, s)], y[OutputRow(2, s)]);
  } else {
    const Eigen::Isometry3d world_from_model = f.model_from_world.inverse(Eigen::Isometry);
    for (int s = 0; s < kNumOutputJoints; ++s)
      out->joints[s] = world_from_model *
                       Eigen::Vector3d(y[OutputRow(0, s)], y[OutputRow(1, s)], y[OutputRow(2, s)]);
  }
  out->inputs = f.inputs;
  out->ok = true;
  out->reason = "";
}

JointEstimate RegressionModel::Apply(const LabelledMarkers& markers) const {
  JointEstimate e;
  Apply(markers, &e);
  return e;
}

}  // namespace yubi

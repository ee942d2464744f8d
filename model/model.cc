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

// Calls f(base, n, idx) for every polynomial term in order: base 0 (index tip, inputs 0..2) or 6
// (thumb tip, 6..8), n = the term's degree, idx[0..n) its coordinates 0..2, non-decreasing.
template <class F>
void ForEachTerm(int degree, F&& f) {
  for (int base : {0, 6}) {
    for (int n = 2; n <= degree; ++n) {
      std::array<int, kMaxDegree> idx{};
      while (true) {
        f(base, n, idx);
        // The next non-decreasing index sequence of length n over {0, 1, 2}.
        int k = n - 1;
        while (k >= 0 && idx[static_cast<size_t>(k)] == 2) --k;
        if (k < 0) break;
        const int v = ++idx[static_cast<size_t>(k)];
        for (int j = k + 1; j < n; ++j) idx[static_cast<size_t>(j)] = v;
      }
    }
  }
}

}  // namespace

int NumPolynomialTerms(int degree) {
  int n = 0;  // per fingertip: (k + 1)(k + 2) / 2 products of degree k
  for (int k = 2; k <= degree; ++k) n += (k + 1) * (k + 2) / 2;
  return 2 * n;
}

std::vector<std::string> PolynomialTermNames(int degree) {
  std::vector<std::string> names;
  ForEachTerm(degree, [&](int base, int n, const std::array<int, kMaxDegree>& idx) {
    const char finger = base == 0 ? '1' : '9';
    std::string name;
    for (int i = 0; i < n;) {
      int j = i;
      while (j < n && idx[static_cast<size_t>(j)] == idx[static_cast<size_t>(i)]) ++j;
      if (!name.empty()) name += '*';
      name += static_cast<char>('x' + idx[static_cast<size_t>(i)]);
      name += finger;
      if (j - i > 1) name += "^" + std::to_string(j - i);
      i = j;
    }
    names.push_back(name);
  });
  return names;
}

void PolynomialTerms(int degree, const InputVector& inputs, PolynomialVector* out) {
  out->resize(NumPolynomialTerms(degree));
  int t = 0;
  ForEachTerm(degree, [&](int base, int n, const std::array<int, kMaxDegree>& idx) {
    double v = 1.0;
    for (int i = 0; i < n; ++i) v *= inputs[base + idx[static_cast<size_t>(i)]] * 0.01;
    (*out)[t++] = v;
  });
}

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
                    "angle_center_deg", "coefficients", "degree", "polynomial", "fit"});
  } else {
    node.CheckKeys({"format", "description", "frame", "angle_convention", "inputs",
                    "angle_center_deg", "coefficients", "degree", "polynomial", "fit", "fallback"});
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

  if (node.Has("degree")) m.degree = static_cast<int>(node["degree"].AsInt(1, kMaxDegree));
  if (m.degree == 1 && node.Has("polynomial"))
    node["polynomial"].Fail("a model of degree 1 has no polynomial terms (set degree: 2 to " +
                            std::to_string(kMaxDegree) + ", or remove polynomial)");
  if (m.degree > 1) {
    if (!node.Has("polynomial"))
      node.Fail("a model of degree " + std::to_string(m.degree) +
                " needs its polynomial: section (the terms' coefficients)");
    const YamlNode poly = node["polynomial"];
    poly.CheckKeys({"terms", "a", "b", "c"});
    const std::vector<std::string> names = PolynomialTermNames(m.degree);
    const int n_terms = static_cast<int>(names.size());
    if (poly.Has("terms")) {
      const YamlNode terms = poly["terms"];
      terms.RequireSequence(static_cast<size_t>(n_terms));
      for (int i = 0; i < n_terms; ++i) {
        if (terms[static_cast<size_t>(i)].AsString() != names[static_cast<size_t>(i)])
          terms[static_cast<size_t>(i)].Fail("expected '" + names[static_cast<size_t>(i)] +
                                             "' (term " + std::to_string(i + 1) + " of a degree-" +
                                             std::to_string(m.degree) + " model)");
      }
    }
    m.polynomial.setZero(kNumOutputs, n_terms);
    for (int c = 0; c < 3; ++c) {
      const YamlNode table = poly[kCoordKeys[c]];
      table.CheckKeys({"2", "3", "4", "5", "7", "8"});
      for (int s = 0; s < kNumOutputJoints; ++s) {
        const YamlNode row = table[std::to_string(kOutputJoints[s])];
        row.RequireSequence(static_cast<size_t>(n_terms));  // one per term
        for (int i = 0; i < n_terms; ++i)
          m.polynomial(OutputRow(c, s), i) = FiniteDouble(row[static_cast<size_t>(i)]);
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
         "c)" +
         std::string(degree > 1 || (fallback && fallback->degree > 1)
                         ? " + sum_t p[i][t] * term_t where a model has a polynomial: "
                           "section (terms: products of the tip positions / 100 mm)"
                         : "") +
         "\n" + std::string(out.c_str()) + "\n";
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
  if (degree > 1) {
    out << YAML::Key << "degree" << YAML::Value << degree;
    out << YAML::Key << "polynomial" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "terms" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const std::string& name : PolynomialTermNames(degree)) out << name;
    out << YAML::EndSeq;
    const int n_terms = static_cast<int>(polynomial.cols());
    std::vector<double> k(static_cast<size_t>(n_terms));
    for (int c = 0; c < 3; ++c) {
      out << YAML::Key << kCoordKeys[c] << YAML::Value << YAML::BeginMap;
      for (int s = 0; s < kNumOutputJoints; ++s) {
        for (int i = 0; i < n_terms; ++i)
          k[static_cast<size_t>(i)] = polynomial(OutputRow(c, s), i);
        out << YAML::Key << kOutputJoints[s] << YAML::Value;
        EmitDoubles(out, k.data(), n_terms);
      }
      out << YAML::EndMap;
    }
    out << YAML::EndMap;
  }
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

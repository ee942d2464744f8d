#include "model/model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>

#include "util/csv.h"
#include "util/error.h"

namespace yubi {
namespace {

constexpr int kJ1 = 0, kJ2 = 1, kJ4 = 3, kJ5 = 4, kJ6 = 5, kJ8 = 7, kJ9 = 8;

const std::string kSource = YUBI_SOURCE_DIR;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

struct CsvRow {
  char coord;
  int joint;
  std::vector<double> k;
};

// tests/data/table1_coefficients.csv: '#' comment lines, a header, then coord,joint,k1..k13.
std::vector<CsvRow> ReadTable1Csv() {
  std::ifstream in(kSource + "/tests/data/table1_coefficients.csv");
  EXPECT_TRUE(in.good());
  std::vector<CsvRow> rows;
  std::string line;
  bool header = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto f = SplitCsvLine(line);
    if (!header) {
      header = true;
      EXPECT_EQ(f.size(), 15u);
      EXPECT_EQ(f[0], "coord");
      continue;
    }
    CsvRow r;
    r.coord = f.at(0).at(0);
    r.joint = std::stoi(f.at(1));
    for (int k = 0; k < 13; ++k) r.k.push_back(std::stod(f.at(2 + k)));
    rows.push_back(r);
  }
  return rows;
}

RegressionModel PaperModel() {
  return RegressionModel::Load(kSource + "/configs/models/noda-table1.yaml");
}

TEST(RegressionModel, Table1FileMatchesThePaperExactly) {
  const RegressionModel m = PaperModel();
  EXPECT_EQ(m.frame, ModelFrame::kWorld);
  EXPECT_EQ(m.angle_convention, AngleConvention::kAtan2);
  for (double c : m.angle_center_deg) EXPECT_EQ(c, 0.0);
  const auto rows = ReadTable1Csv();
  ASSERT_EQ(rows.size(), 18u);
  for (const CsvRow& r : rows) {
    for (int k = 1; k <= 13; ++k)
      EXPECT_EQ(m.at(r.coord, r.joint, k), r.k[k - 1]) << r.coord << r.joint << " k" << k;
  }
  // Spot checks against the paper's table as printed.
  EXPECT_EQ(m.at('x', 2, 1), 0.63);
  EXPECT_EQ(m.at('x', 2, 13), -8.24);
  EXPECT_EQ(m.at('z', 4, 13), 53.64);
  EXPECT_EQ(m.at('y', 8, 8), 0.89);
  // Row layout: coordinate-major, joints 2, 3, 4, 5, 7, 8.
  EXPECT_EQ(m.coefficients(OutputRow(1, OutputSlot(8)), 7), 0.89);
}

// The fixed input of the hand-computed sums below:
//   J1 = (30, 60, 10), J2→J1 = (10, 10, 0): θ = (45, 0, 0)
//   J9 = (−10, 40, 20), J8→J9 = (−10, 0, 10): θ = (180, 135, 90)
LabelledMarkers FixedInput() {
  LabelledMarkers m;
  m.Set(kJ2, {20, 50, 10});
  m.Set(kJ1, {30, 60, 10});
  m.Set(kJ8, {0, 40, 10});
  m.Set(kJ9, {-10, 40, 20});
  return m;
}

TEST(RegressionModel, PaperModelOnAFixedInputEqualsTheHandSum) {
  const RegressionModel m = PaperModel();
  const JointEstimate e = m.Apply(FixedInput());
  ASSERT_TRUE(e.ok) << e.reason;
  // x̂2 = 0.63·30 − 0.07·60 + 0.27·10 − 0.16·45 + 0.16·0 + 0·0 − 0.05·(−10) + 0.05·40 + 0.04·20
  //     + 0.01·180 − 0.20·135 − 0.01·90 − 8.24 = −20.84
  EXPECT_NEAR(e.joint(2).x(), -20.84, 1e-9);
  // ŷ4 = 0.01·30 + 0.05·60 − 0.03·10 + 0.01·45 − 0.02·0 + 0 − 0.05·(−10) + 0.05·40 − 0.01·20
  //     + 0.02·180 − 0.05·135 + 0·90 + 22.78 = 25.38
  EXPECT_NEAR(e.joint(4).y(), 25.38, 1e-9);
  // ẑ8 = 0 + 0 + 0.01·10 + 0 + 0.01·0 + 0 + 0.25·(−10) − 0.12·40 + 0.75·20 − 0.04·180 + 0.24·135
  //     + 0·90 − 7.76 = 25.24
  EXPECT_NEAR(e.joint(8).z(), 25.24, 1e-9);

  // All 18 against the CSV's coefficients and the literal inputs.
  const double in[12] = {30, 60, 10, 45, 0, 0, -10, 40, 20, 180, 135, 90};
  for (const CsvRow& r : ReadTable1Csv()) {
    double sum = r.k[12];
    for (int k = 0; k < 12; ++k) sum += r.k[k] * in[k];
    const int c = r.coord - 'x';
    EXPECT_NEAR(e.joint(r.joint)[c], sum, 1e-9) << r.coord << r.joint;
  }
}

TEST(RegressionModel, MissingInputGivesNotOkAndNaN) {
  const RegressionModel m = PaperModel();
  for (int j : {kJ1, kJ2, kJ8, kJ9}) {
    LabelledMarkers in = FixedInput();
    in.valid.reset(j);
    const JointEstimate e = m.Apply(in);
    EXPECT_FALSE(e.ok);
    EXPECT_NE(std::string(e.reason).find(JointLabel(j)), std::string::npos) << e.reason;
    for (const auto& p : e.joints) EXPECT_TRUE(p.array().isNaN().all());
  }
  RegressionModel wrist = m;
  wrist.frame = ModelFrame::kWrist;
  const JointEstimate e = wrist.Apply(FixedInput());  // no J6
  EXPECT_FALSE(e.ok);
  EXPECT_NE(std::string(e.reason).find("J6"), std::string::npos) << e.reason;
}

// A model that copies the index tip into J2 and the thumb tip into J8 (in its own frame): the world
// estimates must then be the tips themselves, whatever the frame and the hand's pose.
TEST(RegressionModel, EstimatesReturnToTheWorldFrame) {
  RegressionModel copy;
  for (int c = 0; c < 3; ++c) {
    copy.coefficients(OutputRow(c, OutputSlot(2)), c) = 1.0;      // x1, y1, z1
    copy.coefficients(OutputRow(c, OutputSlot(8)), 6 + c) = 1.0;  // x9, y9, z9
  }
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (ModelFrame frame : {ModelFrame::kWorld, ModelFrame::kWrist, ModelFrame::kHand}) {
    copy.frame = frame;
    for (int trial = 0; trial < 20; ++trial) {
      LabelledMarkers m = FixedInput();
      m.Set(kJ6, {0, -80, 0});
      m.Set(kJ4, {15, 0, 5});
      m.Set(kJ5, {-20, -60, 10});
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.linear() =
          Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
      pose.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 400;
      for (auto& p : m.pos) p = pose * p;
      const JointEstimate e = copy.Apply(m);
      ASSERT_TRUE(e.ok) << e.reason;
      EXPECT_NEAR((e.joint(2) - m.pos[kJ1]).norm(), 0.0, 1e-9) << ModelFrameName(frame);
      EXPECT_NEAR((e.joint(8) - m.pos[kJ9]).norm(), 0.0, 1e-9) << ModelFrameName(frame);
    }
  }
}

TEST(RegressionModel, AnglesAreWrappedAroundTheirCentres) {
  // ẑ2 = θxy9: with centre 0 the thumb along −x gives 180; a thumb just past the cut gives −179.
  // With centre 180 the same direction gives +181, continuing the motion.
  RegressionModel m;
  m.coefficients(OutputRow(2, 0), 9) = 1.0;
  LabelledMarkers in = FixedInput();
  in.pos[kJ9] = in.pos[kJ8] + Eigen::Vector3d(-10, -10 * std::tan(M_PI / 180), 0);
  EXPECT_NEAR(m.Apply(in).joint(2).z(), -179, 1e-9);
  m.angle_center_deg[3] = 180;
  EXPECT_NEAR(m.Apply(in).joint(2).z(), 181, 1e-9);
}

TEST(RegressionModel, SaveLoadRoundTripIsExact) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 10);
  RegressionModel m;
  m.frame = ModelFrame::kHand;
  m.angle_convention = AngleConvention::kAtan2Swapped;
  m.description = "round trip";
  for (int r = 0; r < kNumOutputs; ++r)
    for (int k = 0; k < kNumCoefficients; ++k) m.coefficients(r, k) = n(rng);
  m.coefficients(0, 0) = 1.0 / 3.0;
  m.coefficients(0, 1) = -0.0;
  m.coefficients(0, 2) = 1e-300;
  m.angle_center_deg = {0, 12.5, -170.25, 179.999, 0, 90};
  m.fit_info = YamlTree(YAML::Load("{frames_fit: 120, note: test}"));
  const auto path = std::filesystem::temp_directory_path() / "yubi_model_roundtrip.yaml";
  m.Save(path.string());
  const RegressionModel back = RegressionModel::Load(path.string());
  EXPECT_EQ(back.frame, m.frame);
  EXPECT_EQ(back.angle_convention, m.angle_convention);
  EXPECT_EQ(back.description, m.description);
  EXPECT_EQ((back.coefficients - m.coefficients).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(back.angle_center_deg, m.angle_center_deg);
  ASSERT_TRUE(back.fit_info.node().IsMap());
  EXPECT_EQ(back.fit_info.node()["frames_fit"].as<int>(), 120);
  // Copies are independent (yaml-cpp nodes alone would share).
  RegressionModel copy = back;
  copy.fit_info.node()["frames_fit"] = 7;
  EXPECT_EQ(back.fit_info.node()["frames_fit"].as<int>(), 120);
  copy = m;
  EXPECT_EQ(back.fit_info.node()["frames_fit"].as<int>(), 120);

  // The paper's file survives a round trip too.
  const RegressionModel paper = PaperModel();
  const RegressionModel again =
      RegressionModel::FromYaml(YamlNode::LoadString(paper.ToYamlString(), "again.yaml"));
  EXPECT_EQ((again.coefficients - paper.coefficients).cwiseAbs().maxCoeff(), 0.0);
}

TEST(RegressionModel, UnitVectorModelAppliesTheDirectionComponents) {
  // x̂2 = 10·dx1 + 20·dy1 + 30·dz1 + 1 and ẑ8 = 5·dz9 − 2; FixedInput's directions are
  // (1, 1, 0)/√2 and (−1, 0, 1)/√2.
  RegressionModel m;
  m.angle_convention = AngleConvention::kUnitVector;
  m.at('x', 2, 4) = 10;
  m.at('x', 2, 5) = 20;
  m.at('x', 2, 6) = 30;
  m.at('x', 2, 13) = 1;
  m.at('z', 8, 12) = 5;
  m.at('z', 8, 13) = -2;
  const JointEstimate e = m.Apply(FixedInput());
  ASSERT_TRUE(e.ok) << e.reason;
  const double h = std::sqrt(0.5);
  EXPECT_NEAR(e.joint(2).x(), 10 * h + 20 * h + 1, 1e-12);
  EXPECT_NEAR(e.joint(8).z(), 5 * h - 2, 1e-12);
  EXPECT_NEAR(e.inputs[3], h, 1e-15);
  EXPECT_NEAR(e.inputs[9], -h, 1e-15);
  // Nothing is wrapped: a centre left in memory does not touch the unit components.
  m.angle_center_deg[0] = 180;
  EXPECT_NEAR(m.Apply(FixedInput()).joint(2).x(), 10 * h + 20 * h + 1, 1e-12);
}

TEST(RegressionModel, UnitVectorSaveLoadRoundTrip) {
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0, 10);
  RegressionModel m;
  m.frame = ModelFrame::kHand;
  m.angle_convention = AngleConvention::kUnitVector;
  for (int r = 0; r < kNumOutputs; ++r)
    for (int k = 0; k < kNumCoefficients; ++k) m.coefficients(r, k) = n(rng);
  const std::string text = m.ToYamlString();
  EXPECT_NE(text.find("angle_convention: unit_vector"), std::string::npos) << text;
  EXPECT_NE(text.find("inputs: [x1, y1, z1, dx1, dy1, dz1, x9, y9, z9, dx9, dy9, dz9]"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("angle_center_deg"), std::string::npos) << text;
  const RegressionModel back = RegressionModel::FromYaml(YamlNode::LoadString(text, "u.yaml"));
  EXPECT_EQ(back.angle_convention, AngleConvention::kUnitVector);
  EXPECT_EQ(back.frame, ModelFrame::kHand);
  EXPECT_EQ((back.coefficients - m.coefficients).cwiseAbs().maxCoeff(), 0.0);
}

TEST(RegressionModel, FrameDefinedOutputs) {
  EXPECT_TRUE(FrameDefinedOutputs(ModelFrame::kWorld).none());
  EXPECT_TRUE(FrameDefinedOutputs(ModelFrame::kWrist).none());
  const auto hand = FrameDefinedOutputs(ModelFrame::kHand);
  EXPECT_EQ(hand.count(), 3u);
  EXPECT_TRUE(hand.test(OutputRow(1, OutputSlot(4))));  // J4 y
  EXPECT_TRUE(hand.test(OutputRow(2, OutputSlot(4))));  // J4 z
  EXPECT_TRUE(hand.test(OutputRow(2, OutputSlot(5))));  // J5 z
  EXPECT_FALSE(hand.test(OutputRow(0, OutputSlot(4))));
  // They are zero by construction: the hand frame's own definition.
  LabelledMarkers m = FixedInput();
  m.Set(kJ6, {0, -80, 0});
  m.Set(kJ4, {15, 0, 5});
  m.Set(kJ5, {-20, -60, 10});
  Eigen::Isometry3d t;
  ASSERT_TRUE(ComputeModelFromWorld(ModelFrame::kHand, m, &t, nullptr));
  for (int r = 0; r < kNumOutputs; ++r) {
    if (!hand.test(r)) continue;
    const int slot = r % kNumOutputJoints, coord = r / kNumOutputJoints;
    EXPECT_NEAR((t * m.pos[kOutputJoints[slot] - 1])[coord], 0.0, 1e-12) << r;
  }
  EXPECT_TRUE(FrameMarkerOutputs(ModelFrame::kWorld).none());
  EXPECT_TRUE(FrameMarkerOutputs(ModelFrame::kWrist).none());  // J6 is not an output
  const auto markers = FrameMarkerOutputs(ModelFrame::kHand);
  EXPECT_EQ(markers.count(), 2u);
  EXPECT_TRUE(markers.test(OutputSlot(4)));
  EXPECT_TRUE(markers.test(OutputSlot(5)));
}

// A valid model text with one line replaced.
std::string ModelText(const std::string& from = "", const std::string& to = "") {
  std::string text =
      "format: yubi.model/1\n"
      "frame: world\n"
      "angle_convention: atan2\n"
      "inputs: [x1, y1, z1, txy1, txz1, tyz1, x9, y9, z9, txy9, txz9, tyz9]\n"
      "coefficients:\n";
  for (const char* c : {"a", "b", "c"}) {
    text += std::string("  ") + c + ":\n";
    for (int j : kOutputJoints)
      text += "    " + std::to_string(j) + ": [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n";
  }
  if (!from.empty()) {
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
  }
  return text;
}

std::string LoadError(const std::string& text) {
  return ErrorOf([&] { RegressionModel::FromYaml(YamlNode::LoadString(text, "m.yaml")); });
}

TEST(RegressionModel, ValidTextLoads) {
  const RegressionModel m = RegressionModel::FromYaml(YamlNode::LoadString(ModelText(), "m.yaml"));
  EXPECT_EQ(m.at('z', 8, 13), 13.0);
}

TEST(RegressionModel, BadFilesNameFileLineAndKey) {
  // Line numbers: 1 format, 2 frame, 3 convention, 4 inputs, 5 coefficients, 6 a, 7-12 a.2..a.8,
  // 13 b, 14-19 b.2..b.8, 20 c, 21-26 c.2..c.8.
  struct Case {
    std::string from, to, expect;
  } cases[] = {
      {"frame: world", "frame: palm", "m.yaml:2:8: frame: unknown model frame 'palm'"},
      {"angle_convention: atan2", "angle_convention: radians",
       "m.yaml:3:19: angle_convention: unknown angle convention 'radians'"},
      {"format: yubi.model/1", "format: yubi.model/9", "format: unsupported format"},
      {"format: yubi.model/1\n", "format: yubi.model/1\nbogus: 1\n",
       "m.yaml:2:1: bogus: unknown key"},
      {"    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n  b:",
       "    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n    9: [1]\n  b:",
       "coefficients.a.9: unknown key"},
      // A joint with 12 coefficients (the constant forgotten).
      {"  c:\n    2: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n"
       "    3: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]",
       "  c:\n    2: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n"
       "    3: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]",
       "m.yaml:22:8: coefficients.c.3: expected a list of 13 values, got 12"},
      {"  b:\n    2: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n", "  b:\n",
       "coefficients.b: missing key '2'"},
      {"    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n  b:",
       "    8: [1, 2, 3, .nan, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n  b:",
       "m.yaml:12:18: coefficients.a.8[3]: expected a finite number, got '.nan'"},
      {"    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n  b:",
       "    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, -.inf, 13]\n  b:",
       "coefficients.a.8[11]: expected a finite number, got '-.inf'"},
      {"    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n  b:",
       "    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, .NaN]\n  b:",
       "coefficients.a.8[12]: expected a finite number, got '.NaN'"},
      // Text that is no number at all keeps the plain message.
      {"    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n  b:",
       "    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, abc]\n  b:",
       "coefficients.a.8[12]: expected a number, got 'abc'"},
      // The direction inputs' names must match the convention.
      {"angle_convention: atan2", "angle_convention: unit_vector",
       "m.yaml:4:22: inputs[3]: expected 'dx1' (with angle_convention unit_vector the inputs are"},
      {"    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n  b:",
       "    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, nan]\n  b:",
       "coefficients.a.8[12]: expected a finite number, got 'nan'"},
      {"    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]\n  b:",
       "    8: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, inf]\n  b:",
       "coefficients.a.8[12]: expected a finite number"},
      {"txy1, txz1", "txz1, txy1", "inputs[3]: expected 'txy1'"},
      {"frame: world\n", "", "missing key 'frame'"},
  };
  for (const Case& c : cases) {
    const std::string err = LoadError(ModelText(c.from, c.to));
    EXPECT_NE(err.find(c.expect), std::string::npos) << "want: " << c.expect << "\ngot:  " << err;
  }
  EXPECT_NE(LoadError("coefficients: {}\n").find("missing key 'format'"), std::string::npos);
  // unit_vector: its own input names load; it has no angles to centre.
  const std::string unit = ModelText(
      "angle_convention: atan2\ninputs: [x1, y1, z1, txy1, txz1, "
      "tyz1, x9, y9, z9, txy9, txz9, tyz9]",
      "angle_convention: unit_vector\ninputs: [x1, y1, z1, dx1, "
      "dy1, dz1, x9, y9, z9, dx9, dy9, dz9]");
  EXPECT_EQ(LoadError(unit), "");
  EXPECT_EQ(RegressionModel::FromYaml(YamlNode::LoadString(unit, "u.yaml")).angle_convention,
            AngleConvention::kUnitVector);
  EXPECT_EQ(LoadError(ModelText("coefficients:\n",
                                "angle_center_deg: [0, 0, 0, 0, 0, 0]\ncoefficients:\n")),
            "");  // fine for atan2
  std::string unit_centred = unit;
  unit_centred.replace(unit_centred.find("coefficients:\n"), 14,
                       "angle_center_deg: [0, 0, 0, 0, 0, 0]\ncoefficients:\n");
  EXPECT_NE(LoadError(unit_centred)
                .find("angle_center_deg: angle_convention unit_vector has no "
                      "angles to centre"),
            std::string::npos)
      << LoadError(unit_centred);
  const std::string missing_file =
      ErrorOf([] { RegressionModel::Load("/nonexistent/model.yaml"); });
  EXPECT_NE(missing_file.find("/nonexistent/model.yaml: no such file"), std::string::npos);
}

// The polynomial terms: their count, names and values, by hand.
TEST(RegressionModel, PolynomialTermsAreTheTipPositionProducts) {
  EXPECT_EQ(NumPolynomialTerms(1), 0);
  EXPECT_EQ(NumPolynomialTerms(2), 12);
  EXPECT_EQ(NumPolynomialTerms(3), 32);
  EXPECT_EQ(NumPolynomialTerms(4), 62);
  EXPECT_EQ(NumPolynomialTerms(kMaxDegree), kMaxPolynomialTerms);
  const std::vector<std::string> names = PolynomialTermNames(3);
  ASSERT_EQ(names.size(), 32u);
  const std::vector<std::string> index_terms = {
      "x1^2",    "x1*y1",   "x1*z1",    "y1^2",    "y1*z1", "z1^2",    "x1^3",    "x1^2*y1",
      "x1^2*z1", "x1*y1^2", "x1*y1*z1", "x1*z1^2", "y1^3",  "y1^2*z1", "y1*z1^2", "z1^3"};
  for (size_t i = 0; i < index_terms.size(); ++i) EXPECT_EQ(names[i], index_terms[i]) << i;
  EXPECT_EQ(names[16], "x9^2");
  EXPECT_EQ(names[31], "z9^3");
  EXPECT_EQ(PolynomialTermNames(4)[30], "z1^4");

  InputVector in = InputVector::Zero();
  in.segment<3>(0) = Eigen::Vector3d(100, 200, -50);  // u = 1, 2, -0.5
  in.segment<3>(6) = Eigen::Vector3d(-300, 10, 40);   // u = -3, 0.1, 0.4
  in.segment<3>(3) = Eigen::Vector3d(7, 8, 9);        // directions: not in the terms
  PolynomialVector t;
  PolynomialTerms(3, in, &t);
  ASSERT_EQ(t.size(), 32);
  EXPECT_DOUBLE_EQ(t[0], 1.0);       // x1^2
  EXPECT_DOUBLE_EQ(t[1], 2.0);       // x1*y1
  EXPECT_DOUBLE_EQ(t[5], 0.25);      // z1^2
  EXPECT_DOUBLE_EQ(t[10], -1.0);     // x1*y1*z1
  EXPECT_DOUBLE_EQ(t[15], -0.125);   // z1^3
  EXPECT_DOUBLE_EQ(t[16], 9.0);      // x9^2
  EXPECT_DOUBLE_EQ(t[22], -27.0);    // x9^3
  EXPECT_NEAR(t[31], 0.064, 1e-15);  // z9^3

  // Predict adds them: one coefficient on x1*y1*z1 for J3's y.
  RegressionModel m;
  m.degree = 3;
  m.polynomial.setZero(kNumOutputs, 32);
  m.polynomial(OutputRow(1, OutputSlot(3)), 10) = 4.0;
  m.at('y', 3, 13) = 1.5;
  const OutputVector y = m.Predict(in);
  EXPECT_DOUBLE_EQ(y[OutputRow(1, OutputSlot(3))], 1.5 - 4.0);
  EXPECT_DOUBLE_EQ(y[OutputRow(0, OutputSlot(3))], 0.0);
}

TEST(RegressionModel, PolynomialModelSaveLoadRoundTripIsExact) {
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0, 10);
  RegressionModel m;
  m.frame = ModelFrame::kHand;
  m.angle_convention = AngleConvention::kBaseUnitVector;
  m.degree = 3;
  m.polynomial.setZero(kNumOutputs, NumPolynomialTerms(3));
  for (int r = 0; r < kNumOutputs; ++r) {
    for (int k = 0; k < kNumCoefficients; ++k) m.coefficients(r, k) = n(rng);
    for (int k = 0; k < m.polynomial.cols(); ++k) m.polynomial(r, k) = n(rng);
  }
  auto fallback = std::make_shared<RegressionModel>(m);
  RegressionModel main;
  main.frame = ModelFrame::kHand;
  main.angle_convention = AngleConvention::kUnitVector;
  main.fallback = fallback;
  const RegressionModel back =
      RegressionModel::FromYaml(YamlNode::LoadString(main.ToYamlString(), "p.yaml"));
  EXPECT_EQ(back.degree, 1);
  ASSERT_TRUE(back.fallback);
  EXPECT_EQ(back.fallback->degree, 3);
  EXPECT_EQ((back.fallback->coefficients - m.coefficients).cwiseAbs().maxCoeff(), 0.0);
  ASSERT_EQ(back.fallback->polynomial.cols(), m.polynomial.cols());
  EXPECT_EQ((back.fallback->polynomial - m.polynomial).cwiseAbs().maxCoeff(), 0.0);
}

TEST(RegressionModel, BadPolynomialSectionsAreNamed) {
  // A degree-2 model: 12 terms a row.
  std::string row = "[";
  for (int i = 0; i < 12; ++i) row += (i ? ", " : "") + std::to_string(i + 1);
  row += "]";
  std::string poly = "degree: 2\npolynomial:\n";
  for (const char* c : {"a", "b", "c"}) {
    poly += std::string("  ") + c + ":\n";
    for (int j : kOutputJoints) poly += "    " + std::to_string(j) + ": " + row + "\n";
  }
  const std::string good = ModelText() + poly;
  EXPECT_EQ(LoadError(good), "");
  const RegressionModel m = RegressionModel::FromYaml(YamlNode::LoadString(good, "m.yaml"));
  EXPECT_EQ(m.degree, 2);
  EXPECT_EQ(m.polynomial(OutputRow(2, OutputSlot(8)), 11), 12.0);

  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) t.replace(at, from.size(), to);
    return t;
  };
  struct Case {
    std::string text, expect;
  } cases[] = {
      {ModelText() + "degree: 5\n", "degree: value 5 out of range [1, 4]"},
      {ModelText() + "degree: 3\n", "a model of degree 3 needs its polynomial: section"},
      {ModelText() + "degree: 1\npolynomial: {}\n",
       "polynomial: a model of degree 1 has no "
       "polynomial terms"},
      {ModelText() + poly.substr(poly.find("polynomial:")),
       "polynomial: a model of degree 1 has no polynomial terms"},
      {replaced("degree: 2", "degree: 3"), "polynomial.a.2: expected a list of 32 values, got 12"},
      {replaced("    7: " + row, "    7: [1]"), "polynomial.a.7: expected a list of 12 values"},
      {replaced("  b:\n    2: " + row, "  b:\n    2: [1, 2, .nan, 4, 5, 6, 7, 8, 9, 10, 11, 12]"),
       "polynomial.b.2[2]: expected a finite number, got '.nan'"},
      {replaced("polynomial:\n",
                "polynomial:\n  terms: [x1^2, x1*y1, x1*z1, y1^2, y1*z1, z1^2, "
                "x9^2, x9*y9, x9*z9, y9^2, z9^2, y9*z9]\n"),
       "polynomial.terms[10]: expected 'y9*z9' (term 11 of a degree-2 model)"},
      {replaced("polynomial:\n", "polynomial:\n  terms: [x1^2]\n"),
       "polynomial.terms: expected a list of 12 values, got 1"},
      {replaced("polynomial:\n", "polynomial:\n  d: 1\n"), "polynomial.d: unknown key"},
  };
  for (const Case& c : cases) {
    const std::string err = LoadError(c.text);
    EXPECT_NE(err.find(c.expect), std::string::npos) << "want: " << c.expect << "\ngot:  " << err;
  }
}

}  // namespace
}  // namespace yubi

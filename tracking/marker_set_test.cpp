#include "tracking/marker_set.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "util/error.h"

namespace yubi {
namespace {

std::string TwoFingerPath() {
  return std::string(YUBI_SOURCE_DIR) + "/configs/markersets/two_finger.yaml";
}

// A small valid set; tests break one thing at a time.
constexpr const char* kSmall = R"(format: yubi.markerset/1
name: small
markers:
  - {label: A, name: tip}
  - {label: B, name: middle}
  - {label: C, name: base}
  - {label: D, name: side}
chains:
  - {name: main, labels: [A, B, C]}
  - {name: side, labels: [D, C]}
segments:
  - {from: A, to: B, nominal_mm: 20, min_mm: 18, max_mm: 24}
  - {from: B, to: C, nominal_mm: 30, tolerance_mm: 3}
  - {from: D, to: C, nominal_mm: 40, min_mm: 38, max_mm: 42, sd_mm: 0.5}
angles:
  - {at: B, between: [A, C], min_deg: 90}
)";

MarkerSet Parse(const std::string& text) {
  return MarkerSet::FromYaml(YamlNode::LoadString(text, "set.yaml"));
}

// The error message for a broken copy of kSmall: `from` replaced by `to`.
std::string ErrorFor(const std::string& from, const std::string& to) {
  std::string text = kSmall;
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  try {
    Parse(text);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for: " << to;
  return "";
}

TEST(MarkerSet, LoadsTheTwoFingerSet) {
  const MarkerSet s = MarkerSet::Load(TwoFingerPath());
  EXPECT_EQ(s.name, "two_finger");
  ASSERT_EQ(s.size(), 9);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(s.label(i), "J" + std::to_string(i + 1));
  ASSERT_EQ(s.chains.size(), 2u);
  EXPECT_EQ(s.chains[0].name, "index");
  EXPECT_EQ(s.chains[0].markers, (std::vector<int>{0, 1, 2, 3, 5}));
  EXPECT_EQ(s.chains[1].markers, (std::vector<int>{8, 7, 6, 4, 5}));
  EXPECT_EQ(s.segments.size(), 9u);  // eight along the chains, one link across the palm
  EXPECT_GE(s.FindSegment(s.Find("J5"), s.Find("J4")), 0);
  EXPECT_LT(s.FindSegment(s.Find("J1"), s.Find("J9")), 0);
  EXPECT_FALSE(s.angles.empty());
  EXPECT_DOUBLE_EQ(s.scale_min, 0.85);
  EXPECT_DOUBLE_EQ(s.scale_max, 1.15);
  for (const auto& g : s.segments) {
    EXPECT_LE(g.min_mm, g.nominal_mm);
    EXPECT_LE(g.nominal_mm, g.max_mm);
    EXPECT_GT(g.sd_mm, 0);
  }
  std::string error;
  EXPECT_TRUE(s.IsValid(&error)) << error;
}

TEST(MarkerSet, ToleranceAndDefaults) {
  const MarkerSet s = Parse(kSmall);
  const MarkerSet::Segment& bc = s.segments[1];
  EXPECT_DOUBLE_EQ(bc.min_mm, 27);
  EXPECT_DOUBLE_EQ(bc.max_mm, 33);
  EXPECT_DOUBLE_EQ(bc.sd_mm, 1.5);  // (max - min) / 4 when not given
  EXPECT_DOUBLE_EQ(s.segments[2].sd_mm, 0.5);
  EXPECT_DOUBLE_EQ(s.angles[0].max_deg, 180);
  EXPECT_DOUBLE_EQ(s.scale_min, 1);
  EXPECT_FALSE(s.has_subject);
}

TEST(MarkerSet, SavesAndLoadsBack) {
  MarkerSet s = MarkerSet::Load(TwoFingerPath());
  s.has_subject = true;
  s.subject = {"subject 7", 1200, 0.9123};
  s.segments[0].nominal_mm = 19.876;  // written to 0.01 mm
  const std::string path =
      (std::filesystem::temp_directory_path() / "yubi_marker_set_test.yaml").string();
  s.Save(path);
  const MarkerSet r = MarkerSet::Load(path);
  std::filesystem::remove(path);
  EXPECT_EQ(r.name, s.name);
  ASSERT_EQ(r.size(), s.size());
  for (int i = 0; i < s.size(); ++i) {
    EXPECT_EQ(r.markers[i].label, s.markers[i].label);
    EXPECT_EQ(r.markers[i].name, s.markers[i].name);
  }
  ASSERT_EQ(r.chains.size(), s.chains.size());
  for (size_t c = 0; c < s.chains.size(); ++c) EXPECT_EQ(r.chains[c].markers, s.chains[c].markers);
  ASSERT_EQ(r.segments.size(), s.segments.size());
  EXPECT_DOUBLE_EQ(r.segments[0].nominal_mm, 19.88);
  for (size_t k = 1; k < s.segments.size(); ++k) {
    EXPECT_EQ(r.segments[k].from, s.segments[k].from);
    EXPECT_EQ(r.segments[k].to, s.segments[k].to);
    EXPECT_NEAR(r.segments[k].min_mm, s.segments[k].min_mm, 0.005);
    EXPECT_NEAR(r.segments[k].max_mm, s.segments[k].max_mm, 0.005);
    EXPECT_NEAR(r.segments[k].sd_mm, s.segments[k].sd_mm, 0.005);
  }
  ASSERT_EQ(r.angles.size(), s.angles.size());
  EXPECT_EQ(r.angles[0].at, s.angles[0].at);
  EXPECT_DOUBLE_EQ(r.angles[0].min_deg, s.angles[0].min_deg);
  EXPECT_TRUE(r.has_subject);
  EXPECT_EQ(r.subject.name, "subject 7");
  EXPECT_EQ(r.subject.frames, 1200);
  EXPECT_NEAR(r.subject.scale, 0.9123, 1e-9);
  EXPECT_DOUBLE_EQ(r.scale_min, 0.85);
}

TEST(MarkerSet, CannotSaveIntoAMissingFolder) {
  const MarkerSet s = Parse(kSmall);
  EXPECT_THROW(s.Save("/nonexistent-folder/x/set.yaml"), InputError);
}

// Each bad input names the file, the line and the key.
TEST(MarkerSet, ChainThatVisitsAMarkerTwice) {
  const std::string e = ErrorFor("labels: [A, B, C]", "labels: [A, B, C, A]");
  EXPECT_NE(e.find("set.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("chains[0].labels[3]"), std::string::npos) << e;
  EXPECT_NE(e.find("cycle"), std::string::npos) << e;
}

TEST(MarkerSet, ChainsThatCloseACycle) {
  // main A-B-C and side D-C plus a chain C-A... closes A-B-C-A.
  std::string text = kSmall;
  text.replace(text.find("  - {name: side"), 0, "  - {name: loop, labels: [C, A]}\n");
  text.replace(text.find("segments:\n") + 10, 0,
               "  - {from: C, to: A, nominal_mm: 45, min_mm: 40, max_mm: 50}\n");
  try {
    Parse(text);
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("set.yaml:10:"), std::string::npos) << m;
    EXPECT_NE(m.find("chains[1].labels[1]"), std::string::npos) << m;
    EXPECT_NE(m.find("cycle"), std::string::npos) << m;
  }
}

TEST(MarkerSet, UnknownLabelInAChain) {
  const std::string e = ErrorFor("labels: [D, C]", "labels: [D, X]");
  EXPECT_NE(e.find("set.yaml:10:"), std::string::npos) << e;
  EXPECT_NE(e.find("chains[1].labels[1]"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown label 'X'"), std::string::npos) << e;
}

TEST(MarkerSet, UnknownLabelInASegment) {
  const std::string e = ErrorFor("{from: D, to: C", "{from: D, to: Z");
  EXPECT_NE(e.find("set.yaml:14:"), std::string::npos) << e;
  EXPECT_NE(e.find("segments[2].to"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown label 'Z'"), std::string::npos) << e;
}

TEST(MarkerSet, DuplicateLabels) {
  const std::string e = ErrorFor("{label: D, name: side}", "{label: B, name: side}");
  EXPECT_NE(e.find("set.yaml:7:"), std::string::npos) << e;
  EXPECT_NE(e.find("markers[3].label"), std::string::npos) << e;
  EXPECT_NE(e.find("duplicate label 'B'"), std::string::npos) << e;
}

TEST(MarkerSet, MinAboveMax) {
  const std::string e = ErrorFor("min_mm: 18, max_mm: 24", "min_mm: 25, max_mm: 24");
  EXPECT_NE(e.find("set.yaml:12:"), std::string::npos) << e;
  EXPECT_NE(e.find("segments[0].min_mm"), std::string::npos) << e;
  EXPECT_NE(e.find("greater than max_mm"), std::string::npos) << e;
}

TEST(MarkerSet, OtherBadInput) {
  struct Case {
    const char* from;
    const char* to;
    const char* key;      // the key path the message must name
    const char* problem;  // a part of the message
  };
  const Case cases[] = {
      {"yubi.markerset/1", "yubi.markerset/9", "format", "expected format"},
      {"name: small", "name: small\ncolour: red", "colour", "unknown key"},
      {"{label: A, name: tip}", "{label: unlabeled, name: tip}", "markers[0].label", "not usable"},
      {"{label: A, name: tip}", "{label: 'a b', name: tip}", "markers[0].label", "not usable"},
      {"labels: [D, C]", "labels: [D]", "chains[1]", "at least two"},
      {"labels: [D, C]", "labels: [D, A]", "chains[1].labels[1]", "no segment"},
      {"{from: D, to: C, nominal_mm: 40", "{from: C, to: B, nominal_mm: 40", "segments[2]",
       "given twice"},
      {"{from: D, to: C, nominal_mm: 40", "{from: D, to: D, nominal_mm: 40", "segments[2]",
       "two different"},
      {"nominal_mm: 20, min_mm: 18", "nominal_mm: 30, min_mm: 18", "segments[0].nominal_mm",
       "outside"},
      {"nominal_mm: 30, tolerance_mm: 3", "nominal_mm: 30, tolerance_mm: 3, min_mm: 1",
       "segments[1].tolerance_mm", "not both"},
      {"nominal_mm: 30, tolerance_mm: 3", "nominal_mm: 30, tolerance_mm: 31",
       "segments[1].tolerance_mm", "positive"},
      {"sd_mm: 0.5", "sd_mm: 0", "segments[2].sd_mm", "positive"},
      {"nominal_mm: 20, min_mm: 18", "nominal_mm: abc, min_mm: 18", "segments[0].nominal_mm",
       "expected a number"},
      {"{at: B, between: [A, C], min_deg: 90}", "{at: A, between: [B, C], min_deg: 90}",
       "angles[0]", "must both be segments"},
      {"{at: B, between: [A, C], min_deg: 90}", "{at: B, between: [A, C], min_deg: 190}",
       "angles[0].min_deg", "180"},
      {"{at: B, between: [A, C], min_deg: 90}", "{at: B, between: [A], min_deg: 90}",
       "angles[0].between", "2 values"},
  };
  for (const Case& c : cases) {
    const std::string e = ErrorFor(c.from, c.to);
    EXPECT_NE(e.find("set.yaml:"), std::string::npos) << c.to << " → " << e;
    EXPECT_NE(e.find(c.key), std::string::npos) << c.to << " → " << e;
    EXPECT_NE(e.find(c.problem), std::string::npos) << c.to << " → " << e;
  }
}

// A workspace for the tip A, seen from B, C, D.
constexpr const char* kWorkspace = R"(workspaces:
  - label: A
    frame: [C, B, D]
    radius_mm: 5
    points:
      - [10, 2, 0]
      - [12, 3, 1.5]
)";

// kSmall shaped as the reduced set (two chains A-B-C and E-D-C whose free ends are A and E), with
// a workspace for A seen from B, C, D.
std::string WithWorkspace() {
  std::string text = kSmall;
  auto replace = [&](const std::string& from, const std::string& to) {
    text.replace(text.find(from), from.size(), to);
  };
  replace("  - {label: D, name: side}\n",
          "  - {label: D, name: side}\n  - {label: E, name: end}\n");
  replace("labels: [D, C]}", "labels: [E, D, C]}");
  replace("angles:", "  - {from: E, to: D, nominal_mm: 25, min_mm: 20, max_mm: 30}\nangles:");
  return text + kWorkspace;
}

TEST(MarkerSet, WorkspacesLoadSaveAndBack) {
  const MarkerSet s = Parse(WithWorkspace());
  ASSERT_EQ(s.workspaces.size(), 1u);
  const MarkerSet::Workspace& w = s.workspaces[0];
  EXPECT_EQ(s.label(w.marker), "A");
  EXPECT_EQ(s.label(w.frame[0]), "C");
  EXPECT_EQ(s.label(w.frame[1]), "B");
  EXPECT_EQ(s.label(w.frame[2]), "D");
  EXPECT_DOUBLE_EQ(w.radius_mm, 5);
  ASSERT_EQ(w.points.size(), 2u);
  EXPECT_FLOAT_EQ(w.points[1][2], 1.5f);
  const MarkerSet back = MarkerSet::FromYaml(YamlNode::LoadString(s.ToYamlString(), "back.yaml"));
  ASSERT_EQ(back.workspaces.size(), 1u);
  EXPECT_EQ(back.workspaces[0].points, w.points);
  EXPECT_EQ(back.workspaces[0].frame[2], w.frame[2]);
}

TEST(MarkerSet, BadWorkspacesAreNamed) {
  struct Case {
    const char* from;
    const char* to;
    const char* key;
    const char* problem;
  };
  const Case cases[] = {
      {"label: A\n", "label: Q\n", "workspaces[0].label", "unknown label"},
      {"label: A\n", "label: B\n", "workspaces[0]", "not a free end"},
      {"[C, B, D]", "[C, B, A]", "workspaces[0]", "cannot be in the frame"},
      {"[C, B, D]", "[C, B, B]", "workspaces[0]", "three different"},
      {"[C, B, D]", "[C, B]", "workspaces[0].frame", "3 values"},
      {"radius_mm: 5", "radius_mm: 0", "workspaces[0].radius_mm", "0.1"},
      {"      - [12, 3, 1.5]", "      - [12, 3]", "workspaces[0].points[1]", "3"},
      {"      - [12, 3, 1.5]", "      - [12, 3, 1e9]", "workspaces[0].points[1]", "10 m"},
      {"points:\n      - [10, 2, 0]\n      - [12, 3, 1.5]\n", "points: []\n",
       "workspaces[0].points", "at least one point"},
  };
  for (const Case& c : cases) {
    std::string text = WithWorkspace();
    const size_t at = text.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    text.replace(at, std::string(c.from).size(), c.to);
    std::string e;
    try {
      Parse(text);
      ADD_FAILURE() << "no error for " << c.to;
    } catch (const InputError& err) {
      e = err.what();
    }
    EXPECT_NE(e.find(c.key), std::string::npos) << c.to << " → " << e;
    EXPECT_NE(e.find(c.problem), std::string::npos) << c.to << " → " << e;
  }
  // A frame marker that is a free end (D, at the end of kSmall's side chain) moves with its
  // finger.
  try {
    Parse(std::string(kSmall) + kWorkspace);
    ADD_FAILURE() << "no error for a free end in the frame";
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("'D' is a free end"), std::string::npos) << err.what();
  }
  // Two workspaces for one marker.
  std::string twice = WithWorkspace();
  twice += "  - {label: A, frame: [C, B, D], points: [[1, 2, 3]]}\n";
  try {
    Parse(twice);
    ADD_FAILURE() << "no error for a second workspace";
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("second workspace"), std::string::npos) << err.what();
  }
}

TEST(MarkerSet, MarkerOutsideEveryChainAndSegment) {
  std::string text = kSmall;
  text.replace(text.find("chains:"), 0, "  - {label: E, name: lonely}\n");
  try {
    Parse(text);
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("markers[4].label"), std::string::npos) << m;
    EXPECT_NE(m.find("no chain"), std::string::npos) << m;
  }
}

TEST(MarkerSet, MissingFileNamesIt) {
  try {
    MarkerSet::Load("/nonexistent/set.yaml");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/set.yaml"), std::string::npos);
  }
}

TEST(MarkerSet, IsValidChecksSetsBuiltInCode) {
  MarkerSet s = Parse(kSmall);
  std::string error;
  EXPECT_TRUE(s.IsValid(&error)) << error;
  MarkerSet bad = s;
  bad.segments[0].min_mm = 30;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("segments[0]"), std::string::npos) << error;
  bad = s;
  bad.chains[0].markers.push_back(0);  // A-B-C-A
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("cycle"), std::string::npos) << error;
  bad = s;
  bad.markers[1].label = "A";
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("duplicate"), std::string::npos) << error;
}

}  // namespace
}  // namespace yubi

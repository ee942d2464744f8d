// `yubi markerset learn` and `yubi label` as a user runs them: a set learnt from part of a real
// Qualisys glove capture relabels the rest of it, compared with its own labels (the figures checked
// against the files); bad input refused with the file and place and exit code 2.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>

#include "tests/cli_util.h"
#include "util/testing/real_data.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::RunCommand;
using testing::Yubi;

class LabelCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("yubi_label_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  void Write(const std::string& name, const std::string& text) const {
    std::ofstream(P(name)) << text;
  }
  fs::path dir_;
};

constexpr const char* kHand =
    "hand_top,hand_left,hand_right,thumb_tip,thumb_middle,little_tip,little_middle,ring_tip,"
    "ring_middle,middle_middle,middle_tip,index_tip,index_middle";

// Rows of a markers CSV, frame by frame: the labels in file order.
std::map<int64_t, std::vector<std::string>> LabelsByFrame(const std::string& path) {
  std::map<int64_t, std::vector<std::string>> out;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    const size_t a = line.find(','), b = line.find(',', a + 1), c = line.find(',', b + 1);
    out[std::stoll(line.substr(0, a))].push_back(line.substr(b + 1, c - b - 1));
  }
  return out;
}

TEST_F(LabelCli, LearnsAndRelabelsARealGloveCapture) {
  YUBI_REQUIRE_REAL_DATA(tsv, "qualisys_glove/recording_part1.tsv");
  auto r = RunCommand(Yubi() + " markerset learn --markers " + tsv + " --labels " + kHand +
                      " --frames 1-2000 --out " + P("glove.yaml"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("frames        2000"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("13 markers"), std::string::npos) << r.output;
  // The capture's other markers (elbow, shoulder, back, objects) are points like any other; its
  // labels are ignored and compared with.
  r = RunCommand(Yubi() + " label --markers " + tsv + " --marker-set " + P("glove.yaml") +
                 " --frames 2001-3000 --out " + P("out.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::printf("%s", r.output.c_str());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex("right ([0-9.]+) %"))) << r.output;
  const double reported = std::stod(m[1]);
  for (const char* l : {"hand_top ", "thumb_tip ", "index_middle "})
    EXPECT_NE(r.output.find(std::string("\n") + l), std::string::npos) << l;
  // The figure, counted again from the files: the output keeps each frame's points in the
  // input's order.
  r = RunCommand(Yubi() + " convert " + tsv + " " + P("truth.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto truth = LabelsByFrame(P("truth.csv"));
  const auto got = LabelsByFrame(P("out.csv"));
  ASSERT_EQ(got.size(), 1000u);
  EXPECT_EQ(got.begin()->first, 2000);
  const std::string hand = std::string(",") + kHand + ",";
  int64_t present = 0, right = 0;
  for (const auto& [frame, labels] : got) {
    const auto& t = truth.at(frame);
    ASSERT_EQ(t.size(), labels.size()) << frame;
    for (size_t i = 0; i < t.size(); ++i) {
      if (hand.find("," + t[i] + ",") == std::string::npos) continue;
      ++present;
      right += labels[i] == t[i];
    }
  }
  EXPECT_GT(present, 12000);
  EXPECT_NEAR(reported, 100.0 * double(right) / double(present), 0.001);
  // C3D out: one trajectory per marker of the set, the capture's rate.
  r = RunCommand(Yubi() + " label --markers " + tsv + " --marker-set " + P("glove.yaml") +
                 " --frames 2001-3000 --out " + P("out.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Yubi() + " convert " + P("out.c3d") + " " + P("back.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("1000 frames"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("13 trajectories, 100 Hz"), std::string::npos) << r.output;
}

TEST_F(LabelCli, BadInput) {
  // A labelled capture of markers A and B, and a set of A, B and C.
  std::string csv = "frame,timestamp_ns,label,x,y,z\n";
  for (int f = 0; f < 60; ++f) {
    const std::string t = std::to_string(f * 10'000'000LL);
    csv += std::to_string(f) + "," + t + ",A,0,0," + std::to_string(f) + "\n";
    csv += std::to_string(f) + "," + t + ",B,40,0," + std::to_string(f) + "\n";
  }
  Write("ab.csv", csv);
  Write("abc.yaml",
        "format: yubi.markerset/1\n"
        "name: abc\n"
        "markers:\n"
        "  - {label: A}\n"
        "  - {label: B}\n"
        "  - {label: C}\n"
        "segments:\n"
        "  - {from: A, to: B, nominal_mm: 40, tolerance_mm: 2}\n"
        "  - {from: B, to: C, nominal_mm: 30, tolerance_mm: 2}\n");
  auto r = RunCommand(Yubi() + " label --markers " + P("ab.csv") + " --marker-set " +
                      P("abc.yaml") + " --out " + P("out.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(P("abc.yaml") + ":6:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("markers[2].label: the capture " + P("ab.csv") +
                          " is labelled but has no trajectory 'C'"),
            std::string::npos)
      << r.output;

  r = RunCommand(Yubi() + " markerset learn --markers " + P("ab.csv") + " --labels A,C --out " +
                 P("x.yaml"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(P("ab.csv") + ": --labels names 'C', which the capture has no "
                                        "trajectory of (it has: A, B)"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(P("x.yaml")));

  r = RunCommand(Yubi() + " markerset learn --markers " + P("ab.csv") + " --frames 61-70 --out " +
                 P("x.yaml"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--frames 61-70: " + P("ab.csv") + " has only 60 frames"),
            std::string::npos)
      << r.output;
  r = RunCommand(Yubi() + " markerset learn --markers " + P("ab.csv") + " --frames 5 --out " +
                 P("x.yaml"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--frames: expected FIRST-LAST"), std::string::npos) << r.output;

  // Learnt from the two markers; a label never measured in enough frames with the other.
  r = RunCommand(Yubi() + " markerset learn --markers " + P("ab.csv") + " --out " + P("ab.yaml"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("chain         B: B-A"), std::string::npos) << r.output;
  r = RunCommand(Yubi() + " markerset learn --markers " + P("ab.csv") + " --frames 1-20 --out " +
                 P("x.yaml"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(P("ab.csv") + ": markers B are never measured together with the "
                                        "others in 50 frames"),
            std::string::npos)
      << r.output;
}

}  // namespace
}  // namespace yubi

// `yubi convert`, and `yubi eval` reading every marker format, as a user runs them: a synthetic
// recording tracked to CSV and C3D, converted to C3D and TRC, each scored against the recording's
// ground truth alike; a real Qualisys export and a real Vicon C3D converted; bad input refused with
// a clear error and exit code 2.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "tests/cli_util.h"
#include "util/testing/real_data.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::Configs;
using testing::RunCommand;
using testing::Yubi;

class ConvertCli : public testing::TempDirTest {};

// The line of `yubi eval`'s text report that starts with `key`.
std::string Line(const std::string& report, const std::string& key) {
  const size_t at = report.find("\n" + key);
  if (at == std::string::npos) return "";
  return report.substr(at + 1, report.find('\n', at + 1) - at - 1);
}

TEST_F(ConvertCli, EvalScoresEveryFormatAlike) {
  auto r = RunCommand(Yubi() + " synth --config " + Configs() +
                      "/demo.yaml --motion grasp --seconds 0.5 --video raw --out " + P("rec"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Yubi() + " track --recording " + P("rec") + " --out " + P("m.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Yubi() + " track --recording " + P("rec") + " --out " + P("track.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* out : {"m.c3d", "m.trc"}) {
    r = RunCommand(Yubi() + " convert " + P("m.csv") + " " + P(out));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("9 trajectories, 120 Hz"), std::string::npos) << r.output;
  }
  // C3D and TRC hold J1…J9 trajectories: the CSV's unlabelled points are not in them, so the
  // labelled marker-frames and their 3-D error are what every file is scored on.
  std::string first;
  for (const char* f : {"m.c3d", "m.trc", "track.c3d"}) {
    r = RunCommand(Yubi() + " eval --recording " + P("rec") + " --markers " + P(f));
    ASSERT_EQ(r.exit_code, 0) << f << ": " << r.output;
    const std::string scores = Line(r.output, "3-D error") + Line(r.output, "labels");
    ASSERT_FALSE(scores.empty()) << r.output;
    EXPECT_NE(Line(r.output, "labels").find("0 wrong"), std::string::npos) << r.output;
    if (first.empty()) {
      first = scores;
    } else {
      EXPECT_EQ(scores, first) << f;
    }
  }
  r = RunCommand(Yubi() + " eval --recording " + P("rec") + " --markers " + P("m.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::regex right("labels +[0-9.]+ % right \\(([0-9]+) right");
  std::smatch m_csv, m_c3d;
  const std::string csv_labels = Line(r.output, "labels");
  ASSERT_TRUE(std::regex_search(csv_labels, m_csv, right)) << r.output;
  ASSERT_TRUE(std::regex_search(first, m_c3d, right)) << first;
  EXPECT_EQ(m_csv[1], m_c3d[1]);  // the same right labels
}

TEST_F(ConvertCli, RealFilesOfOtherSystems) {
  YUBI_REQUIRE_REAL_DATA(tsv, "qualisys_glove/recording_part1.tsv");
  YUBI_REQUIRE_REAL_DATA(vicon, "ezc3d_testfiles/Vicon.c3d");
  auto r = RunCommand(Yubi() + " convert " + tsv + " " + P("glove.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(tsv): 3000 frames, 62825 points, 21 trajectories, 100 Hz"),
            std::string::npos)
      << r.output;
  r = RunCommand(Yubi() + " convert " + P("glove.c3d") + " " + P("glove.trc"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("wrote " + P("glove.trc") + ": 3000 frames, 21 trajectories, 100 Hz"),
            std::string::npos)
      << r.output;
  r = RunCommand(Yubi() + " convert " + vicon + " " + P("vicon.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(c3d): 580 frames, 29275 points, 51 trajectories, 100 Hz"),
            std::string::npos)
      << r.output;
  r = RunCommand(Yubi() + " convert --rate 50 " + P("vicon.csv") + " " + P("vicon.trc"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("51 trajectories, 50 Hz"), std::string::npos) << r.output;
}

TEST_F(ConvertCli, BadInputIsRefusedByName) {
  struct Case {
    std::string args;
    std::string message;
  };
  fs::copy_file(Configs() + "/demo.yaml", P("demo.yaml"));
  {
    std::ofstream(P("notc3d.c3d")) << std::string(600, 'x');
    std::ofstream(P("m.json")) << "{}";
  }
  const std::vector<Case> cases = {
      {P("notc3d.c3d") + " " + P("o.csv"), P("notc3d.c3d") + ": byte 1: the C3D key is 120"},
      {P("m.json") + " " + P("o.csv"), "'.json' is not known"},
      {P("demo.yaml") + " " + P("o.csv"), "'.yaml' is not known"},
  };
  for (const Case& c : cases) {
    const auto r = RunCommand(Yubi() + " convert " + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << r.output;
  }
}

}  // namespace
}  // namespace yubi

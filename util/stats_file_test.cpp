#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "util/check.h"
#include "util/error.h"
#include "util/file.h"
#include "util/stats.h"

namespace yubi {
namespace {

TEST(Stats, KnownSamples) {
  EXPECT_EQ(Mean({}), 0.0);
  EXPECT_EQ(Std({4.0}), 0.0);
  EXPECT_EQ(Median({}), 0.0);
  EXPECT_DOUBLE_EQ(Mean({1, 2, 3, 6}), 3.0);
  // Sample std of 2,4,4,4,5,5,7,9: mean 5, squared deviations sum 32, over n-1 = 7.
  EXPECT_DOUBLE_EQ(Std({2, 4, 4, 4, 5, 5, 7, 9}), std::sqrt(32.0 / 7.0));
  EXPECT_EQ(Median({5, 1, 3}), 3.0);
  EXPECT_EQ(Median({4, 1, 3, 2}), 3.0);  // the upper middle value, one of the values
}

TEST(Check, NamesTheFieldItsLimitsAndItsValue) {
  EXPECT_EQ(check::Range("epipolar_px", 1.5, 0.01, 100), "");
  EXPECT_EQ(check::Range("epipolar_px", -1, 0.01, 100),
            "epipolar_px must be in [0.01, 100] (is -1)");
  EXPECT_EQ(check::Range("x", std::nan(""), 0, 1), "x must be in [0, 1] (is nan)");
  EXPECT_EQ(check::Range("x", 0, 0, 1), "");  // the limits themselves are in
  EXPECT_EQ(check::Positive("fps", 0), "fps must be positive (is 0)");
  EXPECT_EQ(check::Positive("fps", 120), "");
  EXPECT_EQ(check::NonNegative("gap", -0.5), "gap must not be negative (is -0.5)");
  EXPECT_EQ(check::First({"", check::Positive("b", -2), check::Positive("c", -3)}),
            "b must be positive (is -2)");
  EXPECT_EQ(check::First({"", ""}), "");
  EXPECT_EQ(check::That(false, "a and b exclude each other"), "a and b exclude each other");
}

std::string Read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(File, WritesAtomicallyAndNamesAPathItCannotWrite) {
  const auto dir =
      std::filesystem::temp_directory_path() /
      ("yubi_file_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "a.yaml").string();
  WriteFileAtomically(path, "first\n");
  WriteFileAtomically(path, "second\n");
  EXPECT_EQ(Read(path), "second\n");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  const std::string bad = (dir / "missing" / "b.yaml").string();
  try {
    WriteFileAtomically(bad, "x");
    FAIL() << "a file in a missing folder was written";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace yubi

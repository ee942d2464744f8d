#include "capture/regions.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "util/error.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

fs::path TempFile(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("yubi_regions_" + name + "_" + std::to_string(getpid()));
  fs::remove(p);
  return p;
}

RegionFrame RandomFrame(std::mt19937& rng, int64_t frame, int w, int h) {
  RegionFrame f;
  f.frame = frame;
  f.background = std::uniform_real_distribution<float>(0, 30)(rng);
  f.noise = std::uniform_real_distribution<float>(0.5f, 4)(rng);
  f.threshold = static_cast<int>(rng() % 255);
  const int boxes = static_cast<int>(rng() % 5);
  for (int i = 0; i < boxes; ++i) {
    RegionBox b;
    b.w = static_cast<uint16_t>(1 + rng() % 12);
    b.h = static_cast<uint16_t>(1 + rng() % 12);
    b.x = static_cast<uint16_t>(rng() % (w - b.w + 1));
    b.y = static_cast<uint16_t>(rng() % (h - b.h + 1));
    f.boxes.push_back(b);
    for (int k = 0; k < b.w * b.h; ++k) f.pixels.push_back(static_cast<uint8_t>(rng()));
  }
  return f;
}

void ExpectSame(const RegionFrame& a, const RegionFrame& b) {
  EXPECT_EQ(a.frame, b.frame);
  EXPECT_EQ(a.background, b.background);
  EXPECT_EQ(a.noise, b.noise);
  EXPECT_EQ(a.threshold, b.threshold);
  ASSERT_EQ(a.boxes.size(), b.boxes.size());
  for (size_t i = 0; i < a.boxes.size(); ++i) {
    EXPECT_EQ(a.boxes[i].x, b.boxes[i].x);
    EXPECT_EQ(a.boxes[i].y, b.boxes[i].y);
    EXPECT_EQ(a.boxes[i].w, b.boxes[i].w);
    EXPECT_EQ(a.boxes[i].h, b.boxes[i].h);
  }
  EXPECT_EQ(a.pixels, b.pixels);
}

TEST(Regions, RoundTripAcrossFlushes) {
  const fs::path p = TempFile("roundtrip");
  std::mt19937 rng(3);
  std::vector<RegionFrame> written;
  {
    RegionWriter w(p.string(), 160, 120, 4);
    for (int i = 0; i < 50; ++i) {
      written.push_back(RandomFrame(rng, i * 2, 160, 120));
      w.Append(written.back(), written.back().frame);
      if (i % 7 == 6) w.Flush();  // several zstd frames
    }
    w.Close();
    EXPECT_EQ(w.frames(), 50);
  }
  RegionReader r(p.string(), false);
  EXPECT_EQ(r.width(), 160);
  EXPECT_EQ(r.height(), 120);
  EXPECT_EQ(r.margin(), 4);
  RegionFrame f;
  for (const RegionFrame& want : written) {
    ASSERT_TRUE(r.Next(&f));
    ExpectSame(want, f);
  }
  EXPECT_FALSE(r.Next(&f));
  fs::remove(p);
}

TEST(Regions, PaintAndClearTouchOnlyTheBoxes) {
  std::mt19937 rng(4);
  const RegionFrame f = RandomFrame(rng, 0, 40, 30);
  std::vector<uint8_t> img(40 * 30, 7);
  ASSERT_TRUE(f.Paint(img.data(), 40, 30, 40));
  // Boxes are painted in order: the last one is there exactly.
  if (!f.boxes.empty()) {
    const RegionBox& b = f.boxes.back();
    size_t off = f.pixels.size() - size_t(b.w) * b.h;
    for (int y = 0; y < b.h; ++y)
      for (int x = 0; x < b.w; ++x) EXPECT_EQ(img[size_t(b.y + y) * 40 + b.x + x], f.pixels[off++]);
  }
  f.Clear(img.data(), 40, 30, 40, 7);
  for (uint8_t v : img) EXPECT_EQ(v, 7);
  // A box outside the image is refused.
  RegionFrame bad;
  bad.boxes.push_back({35, 0, 10, 1});
  bad.pixels.assign(10, 1);
  EXPECT_FALSE(bad.Paint(img.data(), 40, 30, 40));
}

TEST(Regions, ACutFileIsReadToItsLastWholeFlushOnlyWhenAsked) {
  const fs::path p = TempFile("cut");
  std::mt19937 rng(5);
  {
    RegionWriter w(p.string(), 64, 64, 4);
    for (int i = 0; i < 20; ++i) {
      const RegionFrame f = RandomFrame(rng, i, 64, 64);
      w.Append(f, i);
      if (i == 9) w.Flush();
    }
    w.Close();
  }
  // A crash in the middle of the second flush.
  const auto size = fs::file_size(p);
  fs::resize_file(p, size - 5);
  {
    RegionReader r(p.string(), true);
    RegionFrame f;
    int n = 0;
    while (r.Next(&f)) EXPECT_EQ(f.frame, n++);
    EXPECT_EQ(n, 10);
  }
  try {
    RegionReader r(p.string(), false);
    RegionFrame f;
    while (r.Next(&f)) {
    }
    FAIL() << "a cut file was read as whole";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cut or damaged"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
  }
  fs::remove(p);
}

TEST(Regions, DamageIsNamedByFileAndByte) {
  const fs::path p = TempFile("damaged");
  std::mt19937 rng(6);
  {
    RegionWriter w(p.string(), 64, 64, 4);
    for (int i = 0; i < 5; ++i) w.Append(RandomFrame(rng, i, 64, 64), i);
  }
  {
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(40);
    f.put('\x5a');
  }
  try {
    RegionReader r(p.string(), false);
    RegionFrame f;
    while (r.Next(&f)) {
    }
    FAIL() << "a damaged file was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("byte 24"), std::string::npos) << e.what();
  }
  std::ofstream(p) << "not regions";
  EXPECT_THROW(RegionReader(p.string(), true), InputError);
  fs::remove(p);
}

}  // namespace
}  // namespace yubi

#include "capture/recording.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

namespace fs = std::filesystem;

namespace yubi {
namespace {

fs::path TempDir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("yubi_rec_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(p);
  return p;
}

SessionInfo TwoCameras(int w, int h) {
  SessionInfo info;
  info.fps = 120;
  info.cameras = {{"left", w, h, "", ""}, {"right", w, h, "", ""}};
  info.marker_set = "two_finger";
  info.source["kind"] = "test";
  return info;
}

std::vector<uint8_t> Noise(std::mt19937& rng, int w, int h) {
  std::vector<uint8_t> img(static_cast<size_t>(w) * h);
  for (auto& p : img) p = static_cast<uint8_t>(rng());
  return img;
}

void RoundTrip(VideoCodec codec) {
  const fs::path dir = TempDir(codec == VideoCodec::kFfv1 ? "ffv1" : "raw");
  const int w = 96, h = 64, n = 30;
  std::mt19937 rng(5);
  std::vector<std::vector<std::vector<uint8_t>>> written(2);
  {
    RecordingWriterOptions opt;
    opt.codec = codec;
    RecordingWriter writer(dir.string(), TwoCameras(w, h), opt);
    for (int f = 0; f < n; ++f) {
      std::vector<RecordingWriter::CameraFrame> set(2);
      std::vector<std::vector<uint8_t>> imgs(2);
      for (int c = 0; c < 2; ++c) {
        set[c].timestamp_ns = f * 8333333LL + c;
        if (c == 1 && f % 7 == 3) {
          set[c].dropped = true;  // no image
          continue;
        }
        imgs[c] = Noise(rng, w, h);
        set[c].image = imgs[c].data();
        set[c].stride = w;
        written[c].push_back(imgs[c]);
      }
      writer.WriteFrameSet(f, set);
    }
    writer.Finish();
  }
  const RecordingReader reader = RecordingReader::Open(dir.string());
  EXPECT_TRUE(reader.info().complete);
  EXPECT_EQ(reader.frame_count(), n);
  EXPECT_EQ(reader.info().frames, n);
  EXPECT_EQ(reader.info().marker_set, "two_finger");
  for (int c = 0; c < 2; ++c) {
    auto stream = reader.OpenCamera(c);
    FrameRow row;
    std::vector<uint8_t> img;
    size_t k = 0;
    int rows = 0;
    while (stream.Next(&row, &img)) {
      EXPECT_EQ(row.frame, rows);
      EXPECT_EQ(row.timestamp_ns, rows * 8333333LL + c);
      ++rows;
      if (!row.ok) continue;
      ASSERT_LT(k, written[c].size());
      EXPECT_EQ(img, written[c][k]) << "camera " << c << " frame " << row.frame;
      ++k;
    }
    EXPECT_EQ(rows, n);
    EXPECT_EQ(k, written[c].size());
  }
  // An independent reader agrees on the codec and pixel format.
  if (codec == VideoCodec::kFfv1 && std::system("command -v ffprobe >/dev/null 2>&1") == 0) {
    const std::string cmd =
        "ffprobe -v error -select_streams v:0 -show_entries "
        "stream=codec_name,pix_fmt,width,height -of csv=p=0 " +
        (dir / "cam0.mkv").string();
    FILE* p = popen(cmd.c_str(), "r");
    char buf[256] = {0};
    ASSERT_NE(fgets(buf, sizeof(buf), p), nullptr);
    pclose(p);
    EXPECT_EQ(std::string(buf), "ffv1,96,64,gray\n");
  }
  fs::remove_all(dir);
}

TEST(Recording, WriterOptionsAreCheckedAndTheBadFieldNamed) {
  EXPECT_EQ(RecordingWriterOptions().Check(), "");
  RecordingWriterOptions o;
  o.slice_threads = 0;
  EXPECT_EQ(o.Check(), "slice_threads must be in [1, 64] (is 0)");
  o = {};
  o.region_margin = 100;
  EXPECT_EQ(o.Check(), "region_margin must be in [0, 64] (is 100)");
}

TEST(Recording, Ffv1RoundTripIsFrameExact) { RoundTrip(VideoCodec::kFfv1); }
TEST(Recording, RawRoundTripIsFrameExact) { RoundTrip(VideoCodec::kRaw); }

fs::path SmallRecording(const std::string& name, bool finish = true) {
  const fs::path dir = TempDir(name);
  RecordingWriter writer(dir.string(), TwoCameras(16, 8), RecordingWriterOptions());
  std::vector<uint8_t> img(16 * 8, 7);
  for (int f = 0; f < 3; ++f)
    writer.WriteFrameSet(f, {{f * 10, img.data(), 16, false}, {f * 10, img.data(), 16, false}});
  if (finish) writer.Finish();
  return dir;
}

std::string OpenError(const fs::path& dir) {
  try {
    RecordingReader::Open(dir.string());
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Recording, MissingVideoNamesCameraAndFile) {
  const fs::path dir = SmallRecording("missing");
  fs::remove(dir / "cam1.mkv");
  const std::string err = OpenError(dir);
  EXPECT_NE(err.find("cam1.mkv"), std::string::npos) << err;
  EXPECT_NE(err.find("'right'"), std::string::npos) << err;
  fs::remove_all(dir);
}

TEST(Recording, FramesCsvNotMatchingVideoIsAnError) {
  const fs::path dir = SmallRecording("mismatch");
  std::ofstream(dir / "frames.csv", std::ios::app) << "3,left,30,ok,1\n";
  const std::string err = OpenError(dir);
  EXPECT_NE(err.find("cam0.mkv: video of camera 'left' has 3 frames but frames.csv lists 4"),
            std::string::npos)
      << err;
  fs::remove_all(dir);
}

TEST(Recording, BadRowsNamed) {
  const fs::path dir = SmallRecording("badrow");
  std::ofstream(dir / "frames.csv", std::ios::app) << "3,middle,30,ok,1\n";
  const std::string err = OpenError(dir);
  EXPECT_NE(err.find("frames.csv:8: camera: 'middle' is not a camera"), std::string::npos) << err;
  fs::remove_all(dir);
}

TEST(Recording, UnfinishedRecordingIsMarkedIncompleteButReadable) {
  const fs::path dir = SmallRecording("unfinished", /*finish=*/false);
  EXPECT_NE(OpenError(dir).find("incomplete"), std::string::npos);
  RecordingReader::Options opt;
  opt.allow_incomplete = true;
  const RecordingReader r = RecordingReader::Open(dir.string(), opt);
  EXPECT_EQ(r.frame_count(), 3);
  fs::remove_all(dir);
}

TEST(Recording, RefusesNonEmptyOrUnwritableFolder) {
  const fs::path dir = SmallRecording("nonempty");
  EXPECT_THROW(RecordingWriter(dir.string(), TwoCameras(16, 8), RecordingWriterOptions()),
               InputError);
  EXPECT_THROW(
      RecordingWriter("/proc/yubi-cannot-write", TwoCameras(16, 8), RecordingWriterOptions()),
      InputError);
  fs::remove_all(dir);
}

TEST(Recording, SessionFileRejectsUnknownFormat) {
  const fs::path dir = SmallRecording("format");
  std::ifstream in(dir / "session.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text.replace(text.find("yubi.recording/1"), 16, "yubi.recording/9");
  std::ofstream(dir / "session.yaml") << text;
  EXPECT_NE(OpenError(dir).find("session.yaml:1:9: format: unsupported recording format"),
            std::string::npos)
      << OpenError(dir);
  fs::remove_all(dir);
}

TEST(Recording, AFrameOfAnotherSizeThanTheRecordingIsRefusedWithTheCameraNamed) {
  // A camera delivering 64x48 into a recording made for 96x64: the writer must not read past the
  // smaller image; it refuses the set, names the camera, and what was written stays readable.
  const fs::path dir = TempDir("wrong_size");
  const int w = 96, h = 64;
  std::mt19937 rng(3);
  const std::vector<uint8_t> good = Noise(rng, w, h), small = Noise(rng, 64, 48);
  {
    RecordingWriterOptions opt;
    opt.codec = VideoCodec::kRaw;
    RecordingWriter writer(dir.string(), TwoCameras(w, h), opt);
    std::vector<RecordingWriter::CameraFrame> set(2);
    for (int c = 0; c < 2; ++c) {
      set[c].image = good.data();
      set[c].width = w;
      set[c].height = h;
      set[c].stride = w;
    }
    writer.WriteFrameSet(0, set);
    set[1].image = small.data();
    set[1].width = 64;
    set[1].height = 48;
    set[1].stride = 64;
    try {
      writer.WriteFrameSet(1, set);
      ADD_FAILURE() << "a 64x48 frame was accepted into a 96x64 recording";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("'right'"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("64x48"), std::string::npos) << e.what();
    }
    // A stride shorter than the width is refused the same way.
    set[1] = set[0];
    set[1].stride = w / 2;
    EXPECT_THROW(writer.WriteFrameSet(1, set), InputError);
    writer.Finish();
  }
  const RecordingReader reader = RecordingReader::Open(dir.string());
  EXPECT_EQ(reader.frame_count(), 1);
  auto stream = reader.OpenCamera(1);
  FrameRow row;
  std::vector<uint8_t> img;
  ASSERT_TRUE(stream.Next(&row, &img));
  EXPECT_EQ(img, good);
  EXPECT_FALSE(stream.Next(&row, &img));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace yubi

namespace yubi {
namespace {

TEST(Recording, AFrameWithoutImageIsAnOkRowWithoutVideo) {
  const fs::path dir = TempDir("novideo_rows");
  std::mt19937 rng(3);
  std::vector<std::vector<uint8_t>> kept;
  {
    RecordingWriter writer(dir.string(), TwoCameras(32, 16), RecordingWriterOptions());
    for (int f = 0; f < 9; ++f) {
      std::vector<RecordingWriter::CameraFrame> set(2);
      const std::vector<uint8_t> img = Noise(rng, 32, 16);
      for (int c = 0; c < 2; ++c) set[c].timestamp_ns = f;
      if (f % 3 == 0) {  // the video keeps every third frame of camera 0
        set[0].image = img.data();
        kept.push_back(img);
      }
      set[1].dropped = f == 4;
      writer.WriteFrameSet(f, set);
      writer.WriteBlobs(f, 0, {Observation{1.5f + f, 2.25f, 3, 40, 1, 0}});
    }
    writer.SetVideoEvery(3, "test");
    writer.Finish();
  }
  const RecordingReader r = RecordingReader::Open(dir.string());
  EXPECT_EQ(r.info().video_every, 3);
  EXPECT_FALSE(r.video_complete());
  int ok = 0, video = 0;
  for (const FrameRow& row : r.rows()) {
    ok += row.ok;
    video += row.video;
    EXPECT_EQ(row.video, row.camera == 0 && row.frame % 3 == 0) << row.frame;
  }
  EXPECT_EQ(ok, 17);
  EXPECT_EQ(video, 3);
  // Every frame keeps its observations, with or without an image.
  const auto blobs = r.ReadBlobs();
  ASSERT_EQ(blobs.size(), 9u);
  for (int f = 0; f < 9; ++f) {
    ASSERT_EQ(blobs[f][0].size(), 1u);
    EXPECT_FLOAT_EQ(blobs[f][0][0].x, 1.5f + f);
  }
  // The image stream has the kept images, in order, and nothing for the others.
  auto s = r.OpenCamera(0);
  FrameRow row;
  std::vector<uint8_t> img;
  size_t k = 0;
  while (s.Next(&row, &img)) {
    EXPECT_EQ(row.ok, row.frame % 3 == 0);
    if (row.ok) {
      EXPECT_EQ(img, kept.at(k++));
    }
  }
  EXPECT_EQ(k, kept.size());
  fs::remove_all(dir);
}

TEST(Recording, ARecordingWithoutTheVideoColumnReads) {
  const fs::path dir = SmallRecording("oldformat");
  std::ofstream(dir / "frames.csv", std::ios::trunc)
      << "frame,camera,timestamp_ns,status\n0,left,0,ok\n0,right,0,ok\n1,left,10,ok\n"
         "1,right,10,dropped\n2,left,20,ok\n";
  std::ofstream(dir / "cam1.mkv", std::ios::trunc).close();  // its one frame left
  fs::remove(dir / "cam1.mkv");
  fs::copy_file(dir / "cam0.mkv", dir / "cam1.mkv");
  const std::string err = OpenError(dir);
  // cam1 has 3 frames for its 1 ok row: the old rule (ok = in the video) still holds.
  EXPECT_NE(err.find("cam1.mkv: video of camera 'right' has 3 frames but frames.csv lists 1"),
            std::string::npos)
      << err;
  std::ofstream(dir / "frames.csv", std::ios::app) << "2,right,20,ok\n3,right,30,ok\n";
  const RecordingReader r = RecordingReader::Open(dir.string());
  EXPECT_TRUE(r.video_complete());
  for (const FrameRow& row : r.rows()) EXPECT_EQ(row.video, row.ok);
  fs::remove_all(dir);
}

TEST(Recording, AnIncompleteRecordingWithACutLastRowReadsWithTheOption) {
  const fs::path dir = SmallRecording("cutrow", /*finish=*/false);
  std::ofstream(dir / "frames.csv", std::ios::app) << "3,left,30,ok,1\n3,rig";
  EXPECT_NE(OpenError(dir).find("read what it holds with --allow-incomplete"), std::string::npos);
  RecordingReader::Options opt;
  opt.allow_incomplete = true;
  const RecordingReader r = RecordingReader::Open(dir.string(), opt);
  // The cut row is left out; the row whose image never reached the video keeps no video.
  EXPECT_EQ(r.frame_count(), 4);
  ASSERT_EQ(r.rows().size(), 7u);
  EXPECT_TRUE(r.rows().back().ok);
  EXPECT_FALSE(r.rows().back().video);
  // A cut row anywhere but at the end is an error without the option; with it the row is left out
  // and said, and the images after it (whose rows can no longer be matched) are not read.
  std::ofstream(dir / "frames.csv", std::ios::app) << "\n4,left,40,ok,0\n";
  EXPECT_THROW(RecordingReader::Open(dir.string()), InputError);
  std::vector<std::string> said;
  opt.on_skip = [&](const std::string& s) { said.push_back(s); };
  const RecordingReader r2 = RecordingReader::Open(dir.string(), opt);
  EXPECT_EQ(r2.frame_count(), 5);
  ASSERT_EQ(r2.rows().size(), 8u);
  EXPECT_FALSE(r2.rows().back().video);
  ASSERT_FALSE(said.empty());
  EXPECT_NE(said[0].find("frames.csv:9: expected 5 fields, got 2 (frame 3): row left out"),
            std::string::npos)
      << said[0];
  fs::remove_all(dir);
}

// A finished recording of noise images (their FFV1 packets hold every byte of the file but its
// headers), with one observation per frame and camera.
fs::path NoiseRecording(const std::string& name, int n, std::vector<std::vector<uint8_t>>* images) {
  const fs::path dir = TempDir(name);
  std::mt19937 rng(11);
  RecordingWriter writer(dir.string(), TwoCameras(64, 48), RecordingWriterOptions());
  for (int f = 0; f < n; ++f) {
    images->push_back(Noise(rng, 64, 48));
    const uint8_t* img = images->back().data();
    writer.WriteFrameSet(f, {{f * 10, img, 64, false}, {f * 10, img, 64, false}});
    for (int c = 0; c < 2; ++c) writer.WriteBlobs(f, c, {Observation{1.5f + f, 2.5f, 3, 40, 0, 0}});
  }
  writer.Finish();
  return dir;
}

// The images camera 0's stream gives, by frame (empty: none), and what was said left out.
std::vector<std::vector<uint8_t>> StreamImages(const fs::path& dir, bool allow,
                                               std::vector<std::string>* said) {
  RecordingReader::Options opt;
  opt.allow_incomplete = allow;
  opt.on_skip = [said](const std::string& s) { said->push_back(s); };
  const RecordingReader r = RecordingReader::Open(dir.string(), opt);
  auto stream = r.OpenCamera(0);
  std::vector<std::vector<uint8_t>> out;
  FrameRow row;
  std::vector<uint8_t> img;
  while (stream.Next(&row, &img)) {
    out.resize(row.frame + 1);
    if (row.ok) out[row.frame] = img;
  }
  return out;
}

TEST(RecordingDamaged, BytesOverwrittenInAVideoNameTheFrameAndTheOthersStillDecode) {
  std::vector<std::vector<uint8_t>> written;
  const int n = 12;
  const fs::path dir = NoiseRecording("overwritten", n, &written);
  const fs::path video = dir / "cam0.mkv";
  {
    std::fstream f(video, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(video) / 2));
    f.write("\xde\xad\xbe\xef\xde\xad\xbe\xef", 8);
  }
  std::vector<std::string> said;
  std::string err;
  try {
    StreamImages(dir, false, &said);
  } catch (const InputError& e) {
    err = e.what();
  }
  EXPECT_NE(err.find(video.string() + ": frame "), std::string::npos) << err;
  EXPECT_NE(err.find("of the video is damaged"), std::string::npos) << err;
  EXPECT_NE(err.find("of camera 'left'"), std::string::npos) << err;
  EXPECT_NE(err.find("--allow-incomplete"), std::string::npos) << err;
  // Read as it is: exactly one image is left out, said with its frame; the others are exact.
  const auto got = StreamImages(dir, true, &said);
  ASSERT_EQ(got.size(), static_cast<size_t>(n));
  int missing = -1;
  for (int f = 0; f < n; ++f) {
    if (got[f].empty()) {
      EXPECT_EQ(missing, -1) << "a second image left out: frame " << f;
      missing = f;
    } else {
      EXPECT_EQ(got[f], written[f]) << "frame " << f;
    }
  }
  ASSERT_GT(missing, 0);
  EXPECT_LT(missing, n - 1);
  ASSERT_EQ(said.size(), 1u);
  EXPECT_NE(said[0].find("the image of frame " + std::to_string(missing) +
                         " of camera 'left' is left out"),
            std::string::npos)
      << said[0];
  EXPECT_NE(err.find("the image of frame " + std::to_string(missing) + " "), std::string::npos)
      << err;
  fs::remove_all(dir);
}

TEST(RecordingDamaged, AVideoCutShortNamesItsFirstFrameWithoutImageAndReadsWithTheOption) {
  std::vector<std::vector<uint8_t>> written;
  const int n = 12;
  const fs::path dir = NoiseRecording("cutvideo", n, &written);
  const fs::path video = dir / "cam0.mkv";
  fs::resize_file(video, fs::file_size(video) / 2);
  const std::string err = OpenError(dir);
  EXPECT_NE(err.find(video.string() + ": video of camera 'left' has "), std::string::npos) << err;
  EXPECT_NE(
      err.find("frames but frames.csv lists 12 frames with video: its images end before frame"),
      std::string::npos)
      << err;
  EXPECT_NE(err.find("--allow-incomplete"), std::string::npos) << err;
  std::vector<std::string> said;
  const auto got = StreamImages(dir, true, &said);
  // The frames before the cut decode exactly; the rest have no image but keep their observations.
  int images = 0;
  for (size_t f = 0; f < got.size(); ++f)
    if (!got[f].empty()) {
      EXPECT_EQ(static_cast<int>(f), images) << "an image after a gap";
      EXPECT_EQ(got[f], written[f]) << "frame " << f;
      ++images;
    }
  EXPECT_GE(images, 2);
  EXPECT_LT(images, n);
  ASSERT_FALSE(said.empty());
  EXPECT_NE(said[0].find("ends after"), std::string::npos) << said[0];
  EXPECT_NE(said[0].find("frame " + std::to_string(images)), std::string::npos) << said[0];
  RecordingReader::Options opt;
  opt.allow_incomplete = true;
  opt.on_skip = [](const std::string&) {};
  const RecordingReader r = RecordingReader::Open(dir.string(), opt);
  EXPECT_FALSE(r.video_complete());
  const auto blobs = r.ReadBlobs();
  ASSERT_EQ(blobs.size(), static_cast<size_t>(n));
  for (int f = 0; f < n; ++f) EXPECT_EQ(blobs[f][0].size(), 1u) << f;
  fs::remove_all(dir);
}

TEST(RecordingDamaged, AVideoWithFewerFramesThanFramesCsvNamesTheFirstFrameWithout) {
  std::vector<std::vector<uint8_t>> written;
  const fs::path dir = NoiseRecording("fewer", 6, &written);
  std::vector<std::vector<uint8_t>> other;
  const fs::path short_dir = NoiseRecording("fewer_src", 4, &other);
  fs::copy_file(short_dir / "cam1.mkv", dir / "cam1.mkv", fs::copy_options::overwrite_existing);
  fs::remove_all(short_dir);
  const std::string err = OpenError(dir);
  EXPECT_NE(err.find("cam1.mkv: video of camera 'right' has 4 frames but frames.csv lists 6 frames "
                     "with video: its images end before frame 4; read the rest with "
                     "--allow-incomplete"),
            std::string::npos)
      << err;
  std::vector<std::string> said;
  RecordingReader::Options opt;
  opt.allow_incomplete = true;
  opt.on_skip = [&](const std::string& s) { said.push_back(s); };
  const RecordingReader r = RecordingReader::Open(dir.string(), opt);
  int video = 0;
  for (const FrameRow& row : r.rows())
    if (row.camera == 1) {
      EXPECT_TRUE(row.ok);
      EXPECT_EQ(row.video, row.frame < 4) << row.frame;
      video += row.video;
    }
  EXPECT_EQ(video, 4);
  ASSERT_EQ(said.size(), 1u);
  EXPECT_NE(said[0].find("cam1.mkv: video of camera 'right' ends after 4 of 6 frames: frame 4 and "
                         "the later ones keep their observations without an image"),
            std::string::npos)
      << said[0];
  fs::remove_all(dir);
}

TEST(RecordingDamaged, AnInterruptedBlobsLineNamesTheFileLineAndFrame) {
  std::vector<std::vector<uint8_t>> written;
  const fs::path dir = NoiseRecording("blobline", 4, &written);
  // Line 4 (frame 1, camera left) loses its tail; the file ends in a line cut short.
  std::string text;
  {
    std::ifstream in(dir / "blobs.csv");
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  size_t line4 = 0;
  for (int i = 0; i < 3; ++i) line4 = text.find('\n', line4) + 1;
  const size_t end4 = text.find('\n', line4);
  text.erase(line4 + 8, end4 - line4 - 8);
  text.resize(text.size() - 4);
  std::ofstream(dir / "blobs.csv", std::ios::trunc) << text;
  const RecordingReader strict = RecordingReader::Open(dir.string());
  std::string err;
  try {
    strict.ReadBlobs();
  } catch (const InputError& e) {
    err = e.what();
  }
  EXPECT_NE(err.find((dir / "blobs.csv").string() + ":4: expected 7 fields, got 3 (frame 1); "
                                                    "read the rest with --allow-incomplete"),
            std::string::npos)
      << err;
  std::vector<std::string> said;
  RecordingReader::Options opt;
  opt.allow_incomplete = true;
  opt.on_skip = [&](const std::string& s) { said.push_back(s); };
  const auto blobs = RecordingReader::Open(dir.string(), opt).ReadBlobs();
  ASSERT_EQ(blobs.size(), 4u);
  for (int f = 0; f < 4; ++f)
    for (int c = 0; c < 2; ++c) {
      const bool lost = (f == 1 && c == 0) || (f == 3 && c == 1);
      ASSERT_EQ(blobs[f][c].size(), lost ? 0u : 1u) << f << " " << c;
      if (!lost) {
        EXPECT_FLOAT_EQ(blobs[f][c][0].x, 1.5f + f);
      }
    }
  ASSERT_EQ(said.size(), 2u);
  EXPECT_NE(said[0].find("blobs.csv:4: expected 7 fields, got 3 (frame 1): observation left out"),
            std::string::npos)
      << said[0];
  EXPECT_NE(said[1].find("blobs.csv:9: the last line is cut short (no line end): left out"),
            std::string::npos)
      << said[1];
  fs::remove_all(dir);
}

TEST(RecordingDamaged, ACutLastFramesRowOfAFinishedRecordingIsNamed) {
  const fs::path dir = SmallRecording("cutlast");
  std::ofstream(dir / "frames.csv", std::ios::app) << "3,lef";
  const std::string err = OpenError(dir);
  EXPECT_NE(err.find("frames.csv:8: the last line is cut short (no line end); read the rows before "
                     "it with --allow-incomplete"),
            std::string::npos)
      << err;
  RecordingReader::Options opt;
  opt.allow_incomplete = true;
  std::vector<std::string> said;
  opt.on_skip = [&](const std::string& s) { said.push_back(s); };
  EXPECT_EQ(RecordingReader::Open(dir.string(), opt).rows().size(), 6u);
  ASSERT_EQ(said.size(), 1u);
  EXPECT_NE(said[0].find("frames.csv:8: the last line is cut short"), std::string::npos) << said[0];
  fs::remove_all(dir);
}

}  // namespace
}  // namespace yubi

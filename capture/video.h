#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace yubi {

// Lossless 8-bit grey video files, written and read frame-exact:
//  - `.mkv`: FFV1 (level 3, slices with CRCs) in Matroska — small, ~40 frames/s a core for noisy
//    1280×1024, slices encoded and decoded in parallel;
//  - `.avi`: raw grey Y800 — large, as fast as the disk.
// The container is chosen by the file extension. libav* stays private to video.cc.
enum class VideoCodec { kFfv1, kRaw };

// Picks the codec from a file name (.mkv → FFV1, .avi → raw); throws InputError for others.
VideoCodec CodecForPath(const std::string& path);

class VideoWriter {
 public:
  // Creates the file; throws InputError naming the file when it cannot be created.
  // `threads` > 1 lets FFV1 encode slices in parallel.
  VideoWriter(const std::string& path, int width, int height, double fps, int threads = 1);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // Appends one frame of width×height bytes with the given row stride. Throws on encoder failure.
  void Write(const uint8_t* data, int stride);
  // Pushes buffered packets to the file so a crash loses at most what came after.
  void Flush();
  // Finalises the file (trailer, index). Called by the destructor if not called before.
  void Close();
  int64_t frames_written() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class VideoReader {
 public:
  // Opens a video; throws InputError naming the file when it is missing, unreadable or not 8-bit
  // grey. `threads` > 1 decodes FFV1 slices in parallel.
  explicit VideoReader(const std::string& path, int threads = 1);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  int width() const;
  int height() const;
  // Decodes the next frame into `out` (width×height bytes, stride = width). False at end of file.
  // A damaged frame (an FFV1 slice failing its checksum, a packet cut short) throws InputError
  // naming the file and the frame's number in the video (from 0); the next Read goes on with the
  // frame after it. Raw video has no checksums: bytes overwritten inside an image go unnoticed.
  bool Read(uint8_t* out);
  const std::string& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Counts a video's frames by reading its packets (no decoding). Throws InputError like VideoReader.
int64_t CountVideoFrames(const std::string& path);

}  // namespace yubi

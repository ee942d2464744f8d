#include "capture/regions.h"

#include <fcntl.h>
#include <unistd.h>
#include <zstd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "util/error.h"

namespace yubi {
namespace {

constexpr char kMagic[8] = {'Y', 'U', 'B', 'I', 'R', 'G', 'N', '1'};
constexpr size_t kHeaderBytes = 24;        // magic, width, height, margin, reserved (u32 each)
constexpr size_t kRecordHeaderBytes = 24;  // frame i64, background f32, noise f32, threshold i32,
                                           // boxes u32
constexpr int kLevel = 1;                  // fast: the writer runs beside the live capture

template <typename T>
void Put(std::string* s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  s->append(b, sizeof(T));
}

template <typename T>
T Get(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

}  // namespace

bool RegionFrame::Paint(uint8_t* image, int width, int height, int stride) const {
  size_t at = 0;
  for (const RegionBox& b : boxes) {
    if (b.w == 0 || b.h == 0 || b.x + b.w > width || b.y + b.h > height) return false;
    if (at + size_t(b.w) * b.h > pixels.size()) return false;
    for (int r = 0; r < b.h; ++r) {
      std::memcpy(image + size_t(b.y + r) * stride + b.x, pixels.data() + at, b.w);
      at += b.w;
    }
  }
  return at == pixels.size();
}

void RegionFrame::Clear(uint8_t* image, int width, int height, int stride, uint8_t fill) const {
  for (const RegionBox& b : boxes) {
    if (b.x + b.w > width || b.y + b.h > height) continue;
    for (int r = 0; r < b.h; ++r) std::memset(image + size_t(b.y + r) * stride + b.x, fill, b.w);
  }
}

RegionWriter::RegionWriter(const std::string& path, int width, int height, int margin)
    : path_(path) {
  if (width <= 0 || height <= 0 || width > 65535 || height > 65535)
    throw InputError(path + ": marker regions need an image of 1..65535 × 1..65535 pixels, not " +
                     std::to_string(width) + "x" + std::to_string(height));
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(path + ": cannot be written: " + std::strerror(errno));
  ZSTD_CCtx* c = ZSTD_createCCtx();
  ZSTD_CCtx_setParameter(c, ZSTD_c_compressionLevel, kLevel);
  ZSTD_CCtx_setParameter(c, ZSTD_c_checksumFlag, 1);
  cctx_ = c;
  // The header goes out uncompressed, at once.
  std::string header(kMagic, sizeof(kMagic));
  Put<uint32_t>(&header, static_cast<uint32_t>(width));
  Put<uint32_t>(&header, static_cast<uint32_t>(height));
  Put<uint32_t>(&header, static_cast<uint32_t>(margin));
  Put<uint32_t>(&header, 0);
  size_t done = 0;
  while (done < header.size()) {
    const ssize_t n = ::write(fd_, header.data() + done, header.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw InputError(path_ + ": write failed: " + std::strerror(errno));
    done += static_cast<size_t>(n);
  }
  bytes_ = static_cast<int64_t>(header.size());
}

RegionWriter::~RegionWriter() {
  try {
    Close();
  } catch (...) {
  }
  ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(cctx_));
}

void RegionWriter::Append(const RegionFrame& f, int64_t frame) {
  Put<int64_t>(&buf_, frame);
  Put<float>(&buf_, f.background);
  Put<float>(&buf_, f.noise);
  Put<int32_t>(&buf_, f.threshold);
  Put<uint32_t>(&buf_, static_cast<uint32_t>(f.boxes.size()));
  for (const RegionBox& b : f.boxes) {
    Put<uint16_t>(&buf_, b.x);
    Put<uint16_t>(&buf_, b.y);
    Put<uint16_t>(&buf_, b.w);
    Put<uint16_t>(&buf_, b.h);
  }
  buf_.append(reinterpret_cast<const char*>(f.pixels.data()), f.pixels.size());
  ++frames_;
}

void RegionWriter::Flush() {
  if (fd_ < 0 || buf_.empty()) return;
  out_.resize(ZSTD_compressBound(buf_.size()));
  const size_t n = ZSTD_compress2(static_cast<ZSTD_CCtx*>(cctx_), out_.data(), out_.size(),
                                  buf_.data(), buf_.size());
  if (ZSTD_isError(n))
    throw InputError(path_ + ": cannot compress marker regions: " + ZSTD_getErrorName(n));
  size_t done = 0;
  while (done < n) {
    const ssize_t k = ::write(fd_, out_.data() + done, n - done);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) throw InputError(path_ + ": write failed: " + std::strerror(errno));
    done += static_cast<size_t>(k);
  }
  bytes_ += static_cast<int64_t>(n);
  buf_.clear();
}

void RegionWriter::Close() {
  if (fd_ < 0) return;
  Flush();
  ::close(fd_);
  fd_ = -1;
}

RegionReader::RegionReader(const std::string& path, bool allow_incomplete)
    : path_(path), allow_incomplete_(allow_incomplete) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the marker regions");
  std::ostringstream ss;
  ss << in.rdbuf();
  file_ = ss.str();
  if (file_.size() < kHeaderBytes || std::memcmp(file_.data(), kMagic, sizeof(kMagic)) != 0)
    throw InputError(path + ": not a marker regions file (no YUBIRGN1 header)");
  width_ = static_cast<int>(Get<uint32_t>(file_.data() + 8));
  height_ = static_cast<int>(Get<uint32_t>(file_.data() + 12));
  margin_ = static_cast<int>(Get<uint32_t>(file_.data() + 16));
  if (width_ <= 0 || height_ <= 0 || width_ > 65535 || height_ > 65535)
    throw InputError(path + ": header: image size " + std::to_string(width_) + "x" +
                     std::to_string(height_) + " is out of range");
  at_ = kHeaderBytes;
  dctx_ = ZSTD_createDCtx();
}

RegionReader::RegionReader(RegionReader&& o) noexcept { *this = std::move(o); }

RegionReader& RegionReader::operator=(RegionReader&& o) noexcept {
  if (this == &o) return *this;
  ZSTD_freeDCtx(static_cast<ZSTD_DCtx*>(dctx_));
  path_ = std::move(o.path_);
  allow_incomplete_ = o.allow_incomplete_;
  file_ = std::move(o.file_);
  at_ = o.at_;
  chunk_ = std::move(o.chunk_);
  chunk_at_ = o.chunk_at_;
  chunk_offset_ = o.chunk_offset_;
  dctx_ = o.dctx_;
  o.dctx_ = nullptr;
  width_ = o.width_;
  height_ = o.height_;
  margin_ = o.margin_;
  return *this;
}

RegionReader::~RegionReader() { ZSTD_freeDCtx(static_cast<ZSTD_DCtx*>(dctx_)); }

bool RegionReader::Refill() {
  chunk_.clear();
  chunk_at_ = 0;
  if (at_ >= file_.size()) return false;
  const char* src = file_.data() + at_;
  const size_t left = file_.size() - at_;
  const std::string where = path_ + ": byte " + std::to_string(at_) + ": ";
  const size_t frame_bytes = ZSTD_findFrameCompressedSize(src, left);
  const unsigned long long size = ZSTD_getFrameContentSize(src, left);
  if (ZSTD_isError(frame_bytes) || size == ZSTD_CONTENTSIZE_ERROR ||
      size == ZSTD_CONTENTSIZE_UNKNOWN) {
    // A frame cut by a crash is the end of an incomplete recording.
    if (allow_incomplete_) {
      at_ = file_.size();
      return false;
    }
    throw InputError(where + "the marker regions end in a cut or damaged zstd frame (" +
                     std::to_string(left) + " bytes; read the recording anyway to stop before it)");
  }
  if (size > (size_t{1} << 31))
    throw InputError(where + "a zstd frame of " + std::to_string(size) + " bytes is too large");
  chunk_.resize(size);
  const size_t n = ZSTD_decompressDCtx(static_cast<ZSTD_DCtx*>(dctx_), chunk_.data(), chunk_.size(),
                                       src, frame_bytes);
  if (ZSTD_isError(n) || n != size)
    throw InputError(where + "damaged marker regions: " +
                     (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "size mismatch"));
  chunk_offset_ = at_;
  at_ += frame_bytes;
  return true;
}

bool RegionReader::Next(RegionFrame* out) {
  while (chunk_at_ >= chunk_.size())
    if (!Refill()) return false;
  const char* p = chunk_.data() + chunk_at_;
  const size_t left = chunk_.size() - chunk_at_;
  auto fail = [&](const std::string& what) {
    throw InputError(path_ + ": zstd frame at byte " + std::to_string(chunk_offset_) +
                     ", record at byte " + std::to_string(chunk_at_) + " of its content: " + what);
  };
  if (left < kRecordHeaderBytes) fail("a record cut short");
  out->frame = Get<int64_t>(p);
  out->background = Get<float>(p + 8);
  out->noise = Get<float>(p + 12);
  out->threshold = Get<int32_t>(p + 16);
  const uint32_t boxes = Get<uint32_t>(p + 20);
  if (boxes > (left - kRecordHeaderBytes) / 8)
    fail(std::to_string(boxes) + " boxes run past the end");
  out->boxes.resize(boxes);
  size_t pixels = 0;
  const char* b = p + kRecordHeaderBytes;
  for (uint32_t i = 0; i < boxes; ++i, b += 8) {
    RegionBox& r = out->boxes[i];
    r.x = Get<uint16_t>(b);
    r.y = Get<uint16_t>(b + 2);
    r.w = Get<uint16_t>(b + 4);
    r.h = Get<uint16_t>(b + 6);
    if (r.w == 0 || r.h == 0 || r.x + r.w > width_ || r.y + r.h > height_)
      fail("box " + std::to_string(i) + " (" + std::to_string(r.x) + "," + std::to_string(r.y) +
           " " + std::to_string(r.w) + "x" + std::to_string(r.h) + ") is outside the " +
           std::to_string(width_) + "x" + std::to_string(height_) + " image");
    pixels += size_t(r.w) * r.h;
  }
  const size_t head = kRecordHeaderBytes + size_t(boxes) * 8;
  if (pixels > left - head) fail("the boxes' pixels run past the end");
  out->pixels.assign(reinterpret_cast<const uint8_t*>(p + head),
                     reinterpret_cast<const uint8_t*>(p + head + pixels));
  chunk_at_ += head + pixels;
  return true;
}

}  // namespace yubi

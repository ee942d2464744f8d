#include "capture/v4l2/v4l2_camera.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capture/testing/camera_conformance.h"

namespace yubi {
namespace {

// ---- A scripted V4L2 device -----------------------------------------------------------------
//
// Implements just enough of the V4L2 capture API for V4l2Camera, with the rules a real vb2 driver
// enforces where getting them wrong would hide a bug (S_FMT and REQBUFS refused while buffers are
// allocated or mapped, QBUF of a queued buffer refused, a descriptor dead for good after unplug).
// Its buffers live in a memfd and Mmap really maps it, so the camera reads pixels through the same
// mmap path as on hardware; a frame's bytes are written into the buffer when it is dequeued.
// Poll never sleeps: it answers at once, so tests run fast and timeouts are deterministic.
class FakeDevice : public V4l2Io {
 public:
  struct ScriptedFrame {
    uint32_t sequence = 0;
    int64_t timestamp_ns = 0;
    uint32_t timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
    bool error = false;                 // V4L2_BUF_FLAG_ERROR
    std::vector<uint8_t> data;          // the frame's bytes, as the device would write them
    std::optional<uint32_t> bytesused;  // default: data.size()
    int eagain_before = 0;              // DQBUF answers EAGAIN this many times first
  };

  ~FakeDevice() override {
    if (memfd_ >= 0) ::close(memfd_);
  }

  // ---- the script ----
  std::string path = "/dev/video-fake";
  uint32_t caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  std::set<uint32_t> formats = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_Y16, V4L2_PIX_FMT_YUYV,
                                V4L2_PIX_FMT_MJPEG};
  uint32_t substitute_format = V4L2_PIX_FMT_GREY;  // answered when asked for one not in `formats`
  std::optional<std::pair<uint32_t, uint32_t>> force_size;  // the driver's only size
  uint32_t row_padding = 0;                                 // bytes after each row
  bool has_timeperframe = true;
  double max_fps = 1000;
  bool has_exposure = true;
  bool has_gain = true;
  uint32_t max_buffers = 32;
  std::deque<ScriptedFrame> frames;

  void Unplug() {
    unplugged_ = true;
    for (auto& [fd, alive] : fds_) alive = false;
  }
  // The device is back, as freshly powered: old descriptors stay dead.
  void Replug() {
    unplugged_ = false;
    ResetDevice();
  }

  // ---- what the camera did ----
  v4l2_pix_format fmt = DefaultFormat();
  v4l2_fract interval{1, 30};
  std::map<uint32_t, int32_t> controls = {{V4L2_CID_EXPOSURE_ABSOLUTE, 100},
                                          {V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_APERTURE_PRIORITY},
                                          {V4L2_CID_GAIN, 16},
                                          {V4L2_CID_AUTOGAIN, 1}};
  int dqbuf_calls = 0;
  int qbuf_calls = 0;
  int poll_calls = 0;
  int live_mappings = 0;
  bool streaming = false;
  uint32_t buffer_count = 0;
  size_t queued_count() const { return queue_.size(); }
  size_t open_fds() const { return fds_.size(); }

  // ---- V4l2Io ----
  int Open(const char* p, int flags) override {
    if (unplugged_ || path != p) return Errno(ENOENT);
    if ((flags & O_ACCMODE) != O_RDWR || !(flags & O_NONBLOCK)) return Errno(EINVAL);
    const int fd = next_fd_++;
    fds_[fd] = true;
    return fd;
  }

  int Close(int fd) override {
    if (!fds_.count(fd)) return Errno(EBADF);
    fds_.erase(fd);
    if (fd == owner_fd_) FreeBuffers();  // the last close frees the queue, as in vb2
    return 0;
  }

  void* Mmap(void* addr, size_t length, int prot, int flags, int fd, off_t offset) override {
    if (int err = CheckFd(fd)) return MapFailed(err);
    if (memfd_ < 0 || !(flags & MAP_SHARED)) return MapFailed(EINVAL);
    const off_t end = offset + static_cast<off_t>(length);
    if (offset % slot_ != 0 || end > static_cast<off_t>(slot_) * buffer_count) {
      return MapFailed(EINVAL);
    }
    void* p = ::mmap(addr, length, prot, flags, memfd_, offset);
    if (p != MAP_FAILED) ++live_mappings;
    return p;
  }

  int Munmap(void* addr, size_t length) override {
    if (::munmap(addr, length) != 0) return -1;
    --live_mappings;
    return 0;
  }

  int Poll(pollfd* fds, nfds_t nfds, int /*timeout_ms*/) override {
    ++poll_calls;
    if (nfds != 1) return Errno(EINVAL);
    fds[0].revents = 0;
    if (CheckFd(fds[0].fd) != 0) {
      fds[0].revents = POLLERR | POLLHUP;  // what v4l2_poll answers for an unregistered device
      return 1;
    }
    if (streaming && !frames.empty() && !queue_.empty()) {
      fds[0].revents = POLLIN;  // may still be followed by EAGAIN: a spurious wake-up
      return 1;
    }
    return 0;  // "timed out", at once
  }

  int Ioctl(int fd, unsigned long request, void* arg) override {
    if (int err = CheckFd(fd)) return Errno(err);
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* cap = static_cast<v4l2_capability*>(arg);
        *cap = v4l2_capability{};
        std::strncpy(reinterpret_cast<char*>(cap->driver), "fake", sizeof(cap->driver));
        std::strncpy(reinterpret_cast<char*>(cap->card), "Fake Camera", sizeof(cap->card));
        cap->capabilities = caps | V4L2_CAP_DEVICE_CAPS;
        cap->device_caps = caps;
        return 0;
      }
      case VIDIOC_G_FMT: {
        auto* f = static_cast<v4l2_format*>(arg);
        if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Errno(EINVAL);
        f->fmt.pix = fmt;
        return 0;
      }
      case VIDIOC_S_FMT: {
        auto* f = static_cast<v4l2_format*>(arg);
        if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Errno(EINVAL);
        if (buffer_count > 0) return Errno(EBUSY);
        v4l2_pix_format& p = f->fmt.pix;
        if (!formats.count(p.pixelformat)) p.pixelformat = substitute_format;
        if (force_size) {
          p.width = force_size->first;
          p.height = force_size->second;
        }
        p.width = std::clamp<uint32_t>(p.width, 16, 4096);
        p.height = std::clamp<uint32_t>(p.height, 16, 4096);
        p.field = V4L2_FIELD_NONE;
        switch (p.pixelformat) {
          case V4L2_PIX_FMT_GREY:
            p.bytesperline = p.width + row_padding;
            break;
          case V4L2_PIX_FMT_Y16:
          case V4L2_PIX_FMT_YUYV:
            p.bytesperline = 2 * p.width + row_padding;
            break;
          case V4L2_PIX_FMT_RGB24:
            p.bytesperline = 3 * p.width + row_padding;
            break;
          default:
            p.bytesperline = 0;  // compressed
        }
        // Compressed: room for the worst case, as drivers reserve.
        p.sizeimage = p.bytesperline > 0 ? p.bytesperline * p.height : 2 * p.width * p.height;
        fmt = p;
        return 0;
      }
      case VIDIOC_G_PARM:
      case VIDIOC_S_PARM: {
        auto* parm = static_cast<v4l2_streamparm*>(arg);
        if (parm->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Errno(EINVAL);
        if (request == VIDIOC_S_PARM && has_timeperframe) {
          const v4l2_fract t = parm->parm.capture.timeperframe;
          if (t.numerator == 0 || t.denominator == 0) return Errno(EINVAL);
          const double fps = std::min(max_fps, static_cast<double>(t.denominator) / t.numerator);
          interval = v4l2_fract{1000, static_cast<uint32_t>(fps * 1000)};
        }
        parm->parm.capture = v4l2_captureparm{};
        parm->parm.capture.capability = has_timeperframe ? V4L2_CAP_TIMEPERFRAME : 0;
        parm->parm.capture.timeperframe = interval;
        return 0;
      }
      case VIDIOC_QUERYCTRL: {
        auto* q = static_cast<v4l2_queryctrl*>(arg);
        const uint32_t id = q->id;
        *q = v4l2_queryctrl{};
        q->id = id;
        q->step = 1;
        if (id == V4L2_CID_EXPOSURE_ABSOLUTE && has_exposure) {
          q->type = V4L2_CTRL_TYPE_INTEGER;
          q->minimum = 1;
          q->maximum = 10000;
          return 0;
        }
        if (id == V4L2_CID_EXPOSURE_AUTO && has_exposure) {
          q->type = V4L2_CTRL_TYPE_MENU;
          q->minimum = 0;
          q->maximum = 3;
          return 0;
        }
        if (id == V4L2_CID_GAIN && has_gain) {
          q->type = V4L2_CTRL_TYPE_INTEGER;
          q->minimum = 0;
          q->maximum = 255;
          return 0;
        }
        if (id == V4L2_CID_AUTOGAIN && has_gain) {
          q->type = V4L2_CTRL_TYPE_BOOLEAN;
          q->minimum = 0;
          q->maximum = 1;
          return 0;
        }
        return Errno(EINVAL);
      }
      case VIDIOC_S_CTRL:
      case VIDIOC_G_CTRL: {
        auto* c = static_cast<v4l2_control*>(arg);
        const bool exposure =
            c->id == V4L2_CID_EXPOSURE_ABSOLUTE || c->id == V4L2_CID_EXPOSURE_AUTO;
        const bool gain = c->id == V4L2_CID_GAIN || c->id == V4L2_CID_AUTOGAIN;
        if (!controls.count(c->id) || (exposure && !has_exposure) || (gain && !has_gain)) {
          return Errno(EINVAL);
        }
        if (request == VIDIOC_S_CTRL) {
          controls[c->id] = c->value;
        } else {
          c->value = controls[c->id];
        }
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* req = static_cast<v4l2_requestbuffers*>(arg);
        if (req->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || req->memory != V4L2_MEMORY_MMAP) {
          return Errno(EINVAL);
        }
        if (streaming || live_mappings > 0) return Errno(EBUSY);
        FreeBuffers();
        if (req->count == 0) return 0;
        req->count = std::min(req->count, max_buffers);
        const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
        slot_ = (fmt.sizeimage + page - 1) / page * page;
        memfd_ = memfd_create("yubi-fake-v4l2", MFD_CLOEXEC);
        if (memfd_ < 0 || ftruncate(memfd_, static_cast<off_t>(slot_ * req->count)) != 0) {
          return Errno(ENOMEM);
        }
        buffer_count = req->count;
        owner_fd_ = fd;
        queued_.assign(buffer_count, false);
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= buffer_count) return Errno(EINVAL);
        b->length = fmt.sizeimage;
        b->m.offset = static_cast<uint32_t>(b->index * slot_);
        b->flags = queued_[b->index] ? V4L2_BUF_FLAG_QUEUED : 0;
        return 0;
      }
      case VIDIOC_QBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        ++qbuf_calls;
        if (b->index >= buffer_count || queued_[b->index]) return Errno(EINVAL);
        queued_[b->index] = true;
        queue_.push_back(b->index);
        return 0;
      }
      case VIDIOC_DQBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        ++dqbuf_calls;
        if (!streaming) return Errno(EINVAL);
        if (frames.empty() || queue_.empty()) return Errno(EAGAIN);
        if (frames.front().eagain_before > 0) {
          --frames.front().eagain_before;
          return Errno(EAGAIN);
        }
        ScriptedFrame f = std::move(frames.front());
        frames.pop_front();
        const uint32_t index = queue_.front();
        queue_.pop_front();
        queued_[index] = false;
        const size_t n = std::min<size_t>(f.data.size(), fmt.sizeimage);
        if (n > 0 && pwrite(memfd_, f.data.data(), n, static_cast<off_t>(index * slot_)) !=
                         static_cast<ssize_t>(n)) {
          return Errno(EIO);
        }
        *b = v4l2_buffer{};
        b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b->memory = V4L2_MEMORY_MMAP;
        b->index = index;
        b->bytesused = f.bytesused.value_or(static_cast<uint32_t>(n));
        b->flags = f.timestamp_flags | (f.error ? V4L2_BUF_FLAG_ERROR : 0);
        b->sequence = f.sequence;
        b->timestamp.tv_sec = f.timestamp_ns / 1'000'000'000;
        b->timestamp.tv_usec = (f.timestamp_ns % 1'000'000'000) / 1000;
        b->length = fmt.sizeimage;
        return 0;
      }
      case VIDIOC_STREAMON:
        if (buffer_count == 0) return Errno(EINVAL);
        streaming = true;
        return 0;
      case VIDIOC_STREAMOFF:
        streaming = false;
        queue_.clear();
        queued_.assign(buffer_count, false);
        return 0;
      default:
        return Errno(ENOTTY);
    }
  }

 private:
  static v4l2_pix_format DefaultFormat() {
    v4l2_pix_format p{};
    p.width = 640;
    p.height = 480;
    p.pixelformat = V4L2_PIX_FMT_GREY;
    p.bytesperline = 640;
    p.sizeimage = 640 * 480;
    p.field = V4L2_FIELD_NONE;
    return p;
  }
  static int Errno(int err) {
    errno = err;
    return -1;
  }
  static void* MapFailed(int err) {
    errno = err;
    return MAP_FAILED;
  }
  int CheckFd(int fd) const {
    const auto it = fds_.find(fd);
    if (it == fds_.end()) return EBADF;
    return it->second ? 0 : ENODEV;
  }
  void FreeBuffers() {
    if (memfd_ >= 0) ::close(memfd_);  // mappings that remain keep the memory alive, as in vb2
    memfd_ = -1;
    buffer_count = 0;
    owner_fd_ = -1;
    streaming = false;
    queue_.clear();
    queued_.clear();
  }
  void ResetDevice() {
    FreeBuffers();
    fmt = DefaultFormat();
    interval = v4l2_fract{1, 30};
  }

  bool unplugged_ = false;
  int next_fd_ = 100;
  std::map<int, bool> fds_;  // open descriptors → still alive
  int memfd_ = -1;
  size_t slot_ = 0;  // bytes per buffer in the memfd, page aligned
  int owner_fd_ = -1;
  std::vector<bool> queued_;
  std::deque<uint32_t> queue_;
};

// ---- Images ---------------------------------------------------------------------------------

uint8_t Pattern(int x, int y, int seed) { return static_cast<uint8_t>(x * 7 + y * 13 + seed * 31); }

std::vector<uint8_t> ExpectedMono8(int w, int h, int seed) {
  std::vector<uint8_t> img(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) img[static_cast<size_t>(y) * w + x] = Pattern(x, y, seed);
  }
  return img;
}

// The device's bytes for the pattern in the given format, `padding` bytes after each row (filled
// with 0xEE so that a reader that uses it shows up).
std::vector<uint8_t> DeviceBytes(uint32_t fourcc, int w, int h, int seed, int padding = 0) {
  const int bpp = fourcc == V4L2_PIX_FMT_GREY ? 1 : 2;
  const size_t stride = static_cast<size_t>(w) * bpp + padding;
  std::vector<uint8_t> out(stride * h, 0xEE);
  for (int y = 0; y < h; ++y) {
    uint8_t* row = out.data() + y * stride;
    for (int x = 0; x < w; ++x) {
      const uint8_t v = Pattern(x, y, seed);
      if (fourcc == V4L2_PIX_FMT_GREY) {
        row[x] = v;
      } else if (fourcc == V4L2_PIX_FMT_YUYV) {
        row[2 * x] = v;                                              // Y
        row[2 * x + 1] = static_cast<uint8_t>(x & 1 ? 0x10 : 0xF0);  // V, U: must be dropped
      } else {
        // Y16, little-endian: v in the high byte, noise in the low one that must be shifted out.
        row[2 * x] = static_cast<uint8_t>(0x5A ^ x);
        row[2 * x + 1] = v;
      }
    }
  }
  return out;
}

std::vector<uint8_t> Pixels(const Frame& f) {
  std::vector<uint8_t> out;
  for (int y = 0; y < f.height; ++y) {
    out.insert(out.end(), f.pixels + static_cast<size_t>(y) * f.stride,
               f.pixels + static_cast<size_t>(y) * f.stride + f.width);
  }
  return out;
}

bool HasNote(const V4l2Camera& cam, const std::string& text) {
  for (const std::string& n : cam.notes()) {
    if (n.find(text) != std::string::npos) return true;
  }
  return false;
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "; ";
  return s;
}

class V4l2CameraTest : public ::testing::Test {
 protected:
  V4l2CameraTest() : dev_(std::make_shared<FakeDevice>()), cam_("cam3", dev_->path, dev_) {}

  CameraSettings Settings(PixelFormat format, int w, int h) {
    CameraSettings s;
    s.format = format;
    s.width = w;
    s.height = h;
    s.buffer_count = 4;
    return s;
  }

  void OpenConfigureStart(const CameraSettings& s) {
    ASSERT_TRUE(cam_.Open()) << cam_.name();
    const Status c = cam_.Configure(s);
    ASSERT_TRUE(c) << c.message;
    const Status st = cam_.Start();
    ASSERT_TRUE(st) << st.message;
  }

  void AddFrame(uint32_t sequence, int64_t timestamp_ns, std::vector<uint8_t> data) {
    FakeDevice::ScriptedFrame f;
    f.sequence = sequence;
    f.timestamp_ns = timestamp_ns;
    f.data = std::move(data);
    dev_->frames.push_back(std::move(f));
  }

  std::shared_ptr<FakeDevice> dev_;
  V4l2Camera cam_;
};

// ---- Open -----------------------------------------------------------------------------------

TEST_F(V4l2CameraTest, OpenNeedsACaptureDeviceThatStreams) {
  dev_->caps = V4L2_CAP_VIDEO_OUTPUT | V4L2_CAP_STREAMING;
  Status s = cam_.Open();
  EXPECT_FALSE(s);
  EXPECT_NE(s.message.find("cam3"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("/dev/video-fake"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("not a video capture device"), std::string::npos) << s.message;
  EXPECT_EQ(cam_.state(), CameraState::kClosed);
  EXPECT_EQ(dev_->open_fds(), 0u);  // the descriptor was not leaked

  dev_->caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_READWRITE;
  s = cam_.Open();
  EXPECT_FALSE(s);
  EXPECT_NE(s.message.find("streaming"), std::string::npos) << s.message;
  EXPECT_EQ(dev_->open_fds(), 0u);

  dev_->caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  s = cam_.Open();
  EXPECT_TRUE(s) << s.message;
  EXPECT_EQ(cam_.state(), CameraState::kOpen);
}

TEST_F(V4l2CameraTest, OpenOfAMissingDeviceNamesThePath) {
  V4l2Camera cam("left", "/dev/video-missing", dev_);
  const Status s = cam.Open();
  EXPECT_FALSE(s);
  EXPECT_NE(s.message.find("left"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("/dev/video-missing"), std::string::npos) << s.message;
  EXPECT_EQ(cam.state(), CameraState::kClosed);
}

// ---- State machine --------------------------------------------------------------------------

TEST_F(V4l2CameraTest, CallsInTheWrongStateFail) {
  Frame f;
  EXPECT_FALSE(cam_.Configure(Settings(PixelFormat::kMono8, 64, 48)));  // not open
  EXPECT_FALSE(cam_.Start());
  EXPECT_EQ(cam_.Grab(10, &f), GrabStatus::kStopped);
  EXPECT_FALSE(cam_.Reopen());

  ASSERT_TRUE(cam_.Open());
  EXPECT_FALSE(cam_.Open());          // already open
  const Status start = cam_.Start();  // before Configure
  EXPECT_FALSE(start);
  EXPECT_NE(start.message.find("Start"), std::string::npos) << start.message;
  EXPECT_EQ(cam_.state(), CameraState::kOpen);
  EXPECT_FALSE(cam_.Stop());

  ASSERT_TRUE(cam_.Configure(Settings(PixelFormat::kMono8, 64, 48)));
  EXPECT_FALSE(cam_.Stop());  // not streaming
  EXPECT_EQ(cam_.Grab(10, &f), GrabStatus::kStopped);
  ASSERT_TRUE(cam_.Start());
  EXPECT_FALSE(cam_.Start());                                           // already streaming
  EXPECT_FALSE(cam_.Configure(Settings(PixelFormat::kMono8, 64, 48)));  // not while streaming
  EXPECT_FALSE(cam_.Reopen());                                          // not lost
  EXPECT_FALSE(cam_.Trigger());                                         // free-running only
  ASSERT_TRUE(cam_.Stop());
  EXPECT_EQ(cam_.state(), CameraState::kStopped);
  EXPECT_EQ(cam_.Grab(10, &f), GrabStatus::kStopped);
  cam_.Close();
  EXPECT_EQ(cam_.state(), CameraState::kClosed);
}

TEST_F(V4l2CameraTest, BadSettingsAreRefusedBeforeTouchingTheDevice) {
  ASSERT_TRUE(cam_.Open());
  CameraSettings s = Settings(PixelFormat::kMono8, 64, 48);
  s.buffer_count = 1;
  EXPECT_FALSE(cam_.Configure(s));
  s = Settings(PixelFormat::kMono8, 64, 48);
  s.trigger = TriggerMode::kHardware;
  const Status t = cam_.Configure(s);
  EXPECT_FALSE(t);
  EXPECT_NE(t.message.find("trigger"), std::string::npos) << t.message;
  s = Settings(PixelFormat::kMono8, -1, 48);
  EXPECT_FALSE(cam_.Configure(s));
  EXPECT_EQ(cam_.state(), CameraState::kOpen);
  EXPECT_EQ(dev_->buffer_count, 0u);
}

// ---- Configure ------------------------------------------------------------------------------

TEST_F(V4l2CameraTest, DriverChangingTheSizeIsReportedInActual) {
  dev_->force_size = std::make_pair(320u, 240u);
  ASSERT_TRUE(cam_.Open());
  const Status s = cam_.Configure(Settings(PixelFormat::kMono8, 1280, 1024));
  ASSERT_TRUE(s) << s.message;
  EXPECT_EQ(cam_.state(), CameraState::kConfigured);
  EXPECT_EQ(cam_.actual().width, 320);
  EXPECT_EQ(cam_.actual().height, 240);
  EXPECT_EQ(cam_.actual().format, PixelFormat::kMono8);
  EXPECT_EQ(cam_.actual().buffer_count, 4);
  EXPECT_TRUE(HasNote(cam_, "320x240")) << Join(cam_.notes());
  // The pool: every buffer mapped once, through the real mmap.
  EXPECT_EQ(dev_->live_mappings, 4);

  ASSERT_TRUE(cam_.Start());
  AddFrame(0, 1000, DeviceBytes(V4L2_PIX_FMT_GREY, 320, 240, 1));
  Frame f;
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(f.width, 320);
  EXPECT_EQ(f.height, 240);
  EXPECT_EQ(Pixels(f), ExpectedMono8(320, 240, 1));
}

TEST_F(V4l2CameraTest, ZeroSizeKeepsTheDevicesOwn) {
  ASSERT_TRUE(cam_.Open());
  ASSERT_TRUE(cam_.Configure(Settings(PixelFormat::kMono8, 0, 0)));
  EXPECT_EQ(cam_.actual().width, 640);
  EXPECT_EQ(cam_.actual().height, 480);
  EXPECT_FALSE(HasNote(cam_, "640x480")) << Join(cam_.notes());
}

TEST_F(V4l2CameraTest, UnsupportedFormatIsRefusedWithAClearError) {
  dev_->formats = {V4L2_PIX_FMT_RGB24};
  dev_->substitute_format = V4L2_PIX_FMT_RGB24;
  ASSERT_TRUE(cam_.Open());
  const Status s = cam_.Configure(Settings(PixelFormat::kMono8, 64, 48));
  EXPECT_FALSE(s);
  EXPECT_NE(s.message.find("cam3"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("/dev/video-fake"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("RGB3"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("GREY"), std::string::npos) << s.message;
  EXPECT_EQ(cam_.state(), CameraState::kOpen);
  EXPECT_EQ(dev_->buffer_count, 0u);
  EXPECT_EQ(dev_->live_mappings, 0);
}

TEST_F(V4l2CameraTest, SupportedSubstituteFormatIsTaken) {
  dev_->formats = {V4L2_PIX_FMT_YUYV};
  dev_->substitute_format = V4L2_PIX_FMT_YUYV;
  OpenConfigureStart(Settings(PixelFormat::kMjpeg, 64, 48));
  EXPECT_EQ(cam_.actual().format, PixelFormat::kYuyv);
  EXPECT_TRUE(HasNote(cam_, "YUYV")) << Join(cam_.notes());
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_YUYV, 64, 48, 2));
  Frame f;
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(Pixels(f), ExpectedMono8(64, 48, 2));
}

TEST_F(V4l2CameraTest, FrameRateExposureAndGainAreSetAndReadBack) {
  dev_->max_fps = 60;
  CameraSettings s = Settings(PixelFormat::kMono8, 64, 48);
  s.fps = 100;
  s.exposure_us = 5000;  // 50 × 100 µs
  s.gain_db = 12;
  ASSERT_TRUE(cam_.Open());
  const Status st = cam_.Configure(s);
  ASSERT_TRUE(st) << st.message;
  EXPECT_DOUBLE_EQ(cam_.actual().fps, 60);
  EXPECT_TRUE(HasNote(cam_, "60 fps")) << Join(cam_.notes());
  EXPECT_EQ(dev_->controls[V4L2_CID_EXPOSURE_ABSOLUTE], 50);
  EXPECT_EQ(dev_->controls[V4L2_CID_EXPOSURE_AUTO], V4L2_EXPOSURE_MANUAL);
  EXPECT_DOUBLE_EQ(cam_.actual().exposure_us, 5000);
  EXPECT_EQ(dev_->controls[V4L2_CID_GAIN], 12);
  EXPECT_EQ(dev_->controls[V4L2_CID_AUTOGAIN], 0);
  EXPECT_DOUBLE_EQ(cam_.actual().gain_db, 12);

  // Out of range: clamped to the control's maximum (10000 × 100 µs), with a note.
  s.exposure_us = 5e6;
  s.fps = 30;
  ASSERT_TRUE(cam_.Configure(s));
  EXPECT_EQ(dev_->controls[V4L2_CID_EXPOSURE_ABSOLUTE], 10000);
  EXPECT_DOUBLE_EQ(cam_.actual().exposure_us, 1e6);
  EXPECT_TRUE(HasNote(cam_, "exposure")) << Join(cam_.notes());
  EXPECT_DOUBLE_EQ(cam_.actual().fps, 30);
}

TEST_F(V4l2CameraTest, AbsentControlsAreSkippedWithANote) {
  dev_->has_exposure = false;
  dev_->has_gain = false;
  dev_->has_timeperframe = false;
  CameraSettings s = Settings(PixelFormat::kMono8, 64, 48);
  s.fps = 90;
  s.exposure_us = 2000;
  s.gain_db = 3;
  ASSERT_TRUE(cam_.Open());
  const Status st = cam_.Configure(s);
  ASSERT_TRUE(st) << st.message;
  EXPECT_TRUE(HasNote(cam_, "no exposure control")) << Join(cam_.notes());
  EXPECT_TRUE(HasNote(cam_, "no gain control")) << Join(cam_.notes());
  EXPECT_TRUE(HasNote(cam_, "frame rate")) << Join(cam_.notes());
  EXPECT_DOUBLE_EQ(cam_.actual().exposure_us, 0);
  EXPECT_DOUBLE_EQ(cam_.actual().gain_db, -1);
  EXPECT_DOUBLE_EQ(cam_.actual().fps, 30);  // what the device runs at
}

TEST_F(V4l2CameraTest, ReconfigureReleasesTheOldPool) {
  ASSERT_TRUE(cam_.Open());
  ASSERT_TRUE(cam_.Configure(Settings(PixelFormat::kMono8, 64, 48)));
  // The fake refuses S_FMT (EBUSY) while buffers exist and REQBUFS while they are mapped, as vb2
  // does: reconfiguring works only if the camera gave the old pool back.
  CameraSettings s = Settings(PixelFormat::kMono16, 32, 16);
  s.buffer_count = 3;
  const Status st = cam_.Configure(s);
  ASSERT_TRUE(st) << st.message;
  EXPECT_EQ(cam_.actual().width, 32);
  EXPECT_EQ(cam_.actual().format, PixelFormat::kMono16);
  EXPECT_EQ(dev_->live_mappings, 3);
  EXPECT_EQ(dev_->buffer_count, 3u);
}

TEST_F(V4l2CameraTest, FewerBuffersThanAskedIsANote) {
  dev_->max_buffers = 2;
  ASSERT_TRUE(cam_.Open());
  CameraSettings s = Settings(PixelFormat::kMono8, 64, 48);
  s.buffer_count = 8;
  ASSERT_TRUE(cam_.Configure(s));
  EXPECT_EQ(cam_.actual().buffer_count, 2);
  EXPECT_TRUE(HasNote(cam_, "granted 2")) << Join(cam_.notes());
}

// ---- Grab -----------------------------------------------------------------------------------

TEST_F(V4l2CameraTest, EagainThenFrame) {
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
  AddFrame(7, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 0));
  dev_->frames.back().eagain_before = 3;
  Frame f;
  ASSERT_EQ(cam_.Grab(1000, &f), GrabStatus::kFrame);
  EXPECT_EQ(f.frame_id, 7u);
  EXPECT_EQ(dev_->dqbuf_calls, 4);  // three EAGAINs, each followed by a poll, then the frame
  EXPECT_EQ(dev_->poll_calls, 3);
}

TEST_F(V4l2CameraTest, NothingArrivingTimesOut) {
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
  Frame f;
  EXPECT_EQ(cam_.Grab(50, &f), GrabStatus::kTimeout);
  EXPECT_EQ(cam_.state(), CameraState::kStreaming);
}

TEST_F(V4l2CameraTest, SpuriousWakeupsEndAtTheDeadline) {
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
  // poll keeps saying "ready" but DQBUF keeps answering EAGAIN: Grab must still give up in time.
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 0));
  dev_->frames.back().eagain_before = 1 << 30;
  Frame f;
  const int64_t t0 = MonotonicNs();
  EXPECT_EQ(cam_.Grab(30, &f), GrabStatus::kTimeout);
  const int64_t elapsed_ms = (MonotonicNs() - t0) / 1'000'000;
  EXPECT_GE(elapsed_ms, 29);
  EXPECT_LT(elapsed_ms, 2000);
}

TEST_F(V4l2CameraTest, SequenceNumbersAndTimestampsAreCarriedIntoTheFrame) {
  cam_.set_index(5);
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
  const int64_t t = 1'234'567'891'234'000;  // µs resolution: what a timeval holds
  AddFrame(41, t, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 0));
  AddFrame(42, t + 8'333'000, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 1));
  AddFrame(45, t + 33'332'000, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 2));  // 2 dropped
  AddFrame(46, 999'000, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 3));
  dev_->frames.back().timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_COPY;  // not the host's clock

  const uint32_t ids[] = {41, 42, 45};
  const int64_t stamps[] = {t, t + 8'333'000, t + 33'332'000};
  for (int i = 0; i < 3; ++i) {
    Frame f;
    const int64_t before = MonotonicNs();
    ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
    const int64_t after = MonotonicNs();
    EXPECT_EQ(f.camera, 5);
    EXPECT_EQ(f.frame_id, ids[i]);
    EXPECT_EQ(f.device_timestamp_ns, stamps[i]);
    EXPECT_GE(f.arrival_ns, before);
    EXPECT_LE(f.arrival_ns, after);
    EXPECT_EQ(Pixels(f), ExpectedMono8(64, 48, i));
  }
  Frame f;
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(f.frame_id, 46u);
  EXPECT_EQ(f.device_timestamp_ns, kNoTimestamp);
}

TEST_F(V4l2CameraTest, Mono8WithPaddedRowsArrivesIntact) {
  dev_->row_padding = 24;
  OpenConfigureStart(Settings(PixelFormat::kMono8, 50, 30));
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 50, 30, 4, 24));
  Frame f;
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(f.stride, 50);  // Mono8 frames are packed whatever the device's padding
  EXPECT_EQ(Pixels(f), ExpectedMono8(50, 30, 4));
}

TEST_F(V4l2CameraTest, YuyvArrivesAsItsLumaPlane) {
  dev_->row_padding = 8;
  OpenConfigureStart(Settings(PixelFormat::kYuyv, 64, 48));
  EXPECT_EQ(cam_.actual().format, PixelFormat::kYuyv);
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_YUYV, 64, 48, 5, 8));
  Frame f;
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(Pixels(f), ExpectedMono8(64, 48, 5));
}

TEST_F(V4l2CameraTest, Mono16ArrivesShifted) {
  CameraSettings s = Settings(PixelFormat::kMono16, 64, 48);
  s.mono16_shift = 8;
  OpenConfigureStart(s);
  EXPECT_EQ(cam_.actual().format, PixelFormat::kMono16);
  EXPECT_EQ(cam_.actual().mono16_shift, 8);
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_Y16, 64, 48, 6));
  Frame f;
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(Pixels(f), ExpectedMono8(64, 48, 6));
}

TEST_F(V4l2CameraTest, MjpegIsDecoded) {
  OpenConfigureStart(Settings(PixelFormat::kMjpeg, 64, 48));
  EXPECT_EQ(cam_.actual().format, PixelFormat::kMjpeg);
  cv::Mat img(48, 64, CV_8UC1, cv::Scalar(40));
  img(cv::Rect(16, 8, 24, 16)).setTo(220);  // a bright "marker"
  std::vector<uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", img, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95}));
  AddFrame(3, 0, jpeg);
  Frame f;
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  const cv::Mat got(f.height, f.width, CV_8UC1, const_cast<uint8_t*>(f.pixels), f.stride);
  EXPECT_LE(cv::norm(got, img, cv::NORM_INF), 12);  // lossy, but close
  // A corrupt frame is incomplete, not a crash.
  AddFrame(4, 0, std::vector<uint8_t>(jpeg.begin(), jpeg.begin() + 40));
  EXPECT_EQ(cam_.Grab(100, &f), GrabStatus::kIncomplete);
}

TEST_F(V4l2CameraTest, BuffersAreRecycledOnTheNextGrab) {
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
  EXPECT_EQ(dev_->queued_count(), 4u);
  for (int i = 0; i < 20; ++i) AddFrame(i, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, i));
  for (int i = 0; i < 20; ++i) {
    Frame f;
    ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame) << i;
    EXPECT_EQ(f.frame_id, static_cast<uint64_t>(i));
    // The buffer behind this frame stays out of the queue until the next Grab.
    EXPECT_EQ(dev_->queued_count(), 3u);
    EXPECT_EQ(Pixels(f), ExpectedMono8(64, 48, i));
  }
  // 20 frames through a pool of 4: nothing allocated or mapped after Configure.
  EXPECT_EQ(dev_->live_mappings, 4);
}

TEST_F(V4l2CameraTest, ErrorAndShortBuffersAreIncomplete) {
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 0));
  dev_->frames.back().error = true;
  AddFrame(1, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 1));
  dev_->frames.back().bytesused = 64 * 47;  // a row short
  AddFrame(2, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 2));

  Frame f;
  EXPECT_EQ(cam_.Grab(100, &f), GrabStatus::kIncomplete);
  EXPECT_EQ(dev_->queued_count(), 4u);  // given straight back
  EXPECT_EQ(cam_.Grab(100, &f), GrabStatus::kIncomplete);
  EXPECT_EQ(cam_.incomplete_frames(), 2u);
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(f.frame_id, 2u);
  EXPECT_EQ(Pixels(f), ExpectedMono8(64, 48, 2));
  EXPECT_EQ(cam_.state(), CameraState::kStreaming);
}

TEST_F(V4l2CameraTest, StopAndStartAgain) {
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 0));
  Frame f;
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  ASSERT_TRUE(cam_.Stop());
  EXPECT_FALSE(dev_->streaming);
  ASSERT_TRUE(cam_.Start());  // queues all four again: none may be left "held" from before
  EXPECT_EQ(dev_->queued_count(), 4u);
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 1));
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(Pixels(f), ExpectedMono8(64, 48, 1));
}

TEST_F(V4l2CameraTest, CloseReleasesEverything) {
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 0));
  Frame f;
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  cam_.Close();
  EXPECT_EQ(cam_.state(), CameraState::kClosed);
  EXPECT_EQ(dev_->live_mappings, 0);
  EXPECT_EQ(dev_->open_fds(), 0u);
  // And it can be used again.
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
}

TEST_F(V4l2CameraTest, DestructorReleasesEverything) {
  {
    V4l2Camera cam("tmp", dev_->path, dev_);
    ASSERT_TRUE(cam.Open());
    ASSERT_TRUE(cam.Configure(Settings(PixelFormat::kMono8, 64, 48)));
    ASSERT_TRUE(cam.Start());
  }
  EXPECT_EQ(dev_->live_mappings, 0);
  EXPECT_EQ(dev_->open_fds(), 0u);
}

// ---- Unplug and replug ----------------------------------------------------------------------

TEST_F(V4l2CameraTest, UnplugIsLostAndReopenWorksOnceTheDeviceIsBack) {
  CameraSettings s = Settings(PixelFormat::kMono8, 64, 48);
  s.fps = 60;
  OpenConfigureStart(s);
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 0));
  Frame f;
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);

  dev_->Unplug();
  EXPECT_EQ(cam_.Grab(100, &f), GrabStatus::kLost);
  EXPECT_EQ(cam_.state(), CameraState::kLost);
  EXPECT_NE(cam_.last_error().find("cam3"), std::string::npos) << cam_.last_error();
  EXPECT_NE(cam_.last_error().find("/dev/video-fake"), std::string::npos) << cam_.last_error();
  EXPECT_EQ(cam_.Grab(100, &f), GrabStatus::kLost);  // stays lost
  EXPECT_FALSE(cam_.Start());

  const Status gone = cam_.Reopen();
  EXPECT_FALSE(gone);
  EXPECT_NE(gone.message.find("/dev/video-fake"), std::string::npos) << gone.message;
  EXPECT_EQ(cam_.state(), CameraState::kLost);
  EXPECT_EQ(dev_->live_mappings, 0);  // the dead pool was let go
  EXPECT_EQ(dev_->open_fds(), 0u);

  dev_->Replug();
  const Status back = cam_.Reopen();
  ASSERT_TRUE(back) << back.message;
  EXPECT_EQ(cam_.state(), CameraState::kConfigured);
  EXPECT_EQ(cam_.actual().width, 64);
  EXPECT_DOUBLE_EQ(cam_.actual().fps, 60);  // the last settings, restored
  EXPECT_EQ(dev_->live_mappings, 4);
  EXPECT_EQ(dev_->open_fds(), 1u);
  ASSERT_TRUE(cam_.Start());
  AddFrame(0, 0, DeviceBytes(V4L2_PIX_FMT_GREY, 64, 48, 9));
  ASSERT_EQ(cam_.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(Pixels(f), ExpectedMono8(64, 48, 9));
}

TEST_F(V4l2CameraTest, UnplugWhileWaitingIsLost) {
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
  Frame f;
  EXPECT_EQ(cam_.Grab(10, &f), GrabStatus::kTimeout);
  dev_->Unplug();
  EXPECT_EQ(cam_.Grab(10, &f), GrabStatus::kLost);
  EXPECT_NE(cam_.last_error().find("No such device"), std::string::npos) << cam_.last_error();
}

TEST_F(V4l2CameraTest, UnplugDuringConfigureIsLost) {
  ASSERT_TRUE(cam_.Open());
  dev_->Unplug();
  const Status s = cam_.Configure(Settings(PixelFormat::kMono8, 64, 48));
  EXPECT_FALSE(s);
  EXPECT_EQ(cam_.state(), CameraState::kLost);
  dev_->Replug();
  ASSERT_TRUE(cam_.Reopen()) << cam_.last_error();
  EXPECT_EQ(cam_.state(), CameraState::kConfigured);
  EXPECT_EQ(cam_.actual().width, 64);
}

TEST_F(V4l2CameraTest, UnplugWhileStoppedIsLostOnStart) {
  OpenConfigureStart(Settings(PixelFormat::kMono8, 64, 48));
  ASSERT_TRUE(cam_.Stop());
  dev_->Unplug();
  EXPECT_FALSE(cam_.Start());
  EXPECT_EQ(cam_.state(), CameraState::kLost);
  cam_.Close();  // a lost camera can always be closed
  EXPECT_EQ(cam_.state(), CameraState::kClosed);
  EXPECT_EQ(dev_->live_mappings, 0);
  EXPECT_EQ(dev_->open_fds(), 0u);
}

// ---- A real device, when there is one ---------------------------------------------------------

TEST(V4l2RealDeviceTest, StreamsFrames) {
  std::vector<std::string> candidates;
  const char* env = std::getenv("YUBI_V4L2_DEVICE");
  const bool named = env != nullptr && *env != '\0';
  if (named) {
    candidates.push_back(env);
  } else {
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator("/dev", ec)) {
      if (e.path().filename().string().rfind("video", 0) == 0) candidates.push_back(e.path());
    }
    std::sort(candidates.begin(), candidates.end());
  }
  if (candidates.empty()) {
    GTEST_SKIP() << "no V4L2 device: no /dev/video* here and YUBI_V4L2_DEVICE is not set";
  }

  std::string reasons;
  for (const std::string& path : candidates) {
    V4l2Camera cam("real", path);
    Status s = cam.Open();
    if (!s) {  // e.g. a UVC camera's metadata node
      reasons += s.message + "; ";
      continue;
    }
    // Grey first; the driver answers with what it has, and only an unusable answer is refused.
    for (PixelFormat format : {PixelFormat::kMono8, PixelFormat::kYuyv, PixelFormat::kMjpeg}) {
      CameraSettings settings;
      settings.format = format;
      settings.buffer_count = 4;
      s = cam.Configure(settings);
      if (s) break;
    }
    if (!s) {
      reasons += s.message + "; ";
      continue;
    }
    ASSERT_TRUE(cam.Start()) << path;
    int frames = 0;
    uint64_t last_id = 0;
    int64_t last_arrival = 0;
    for (int i = 0; i < 30 && frames < 5; ++i) {
      Frame f;
      const GrabStatus g = cam.Grab(2000, &f);
      ASSERT_NE(g, GrabStatus::kLost) << cam.last_error();
      if (g != GrabStatus::kFrame) continue;
      EXPECT_EQ(f.width, cam.actual().width);
      EXPECT_EQ(f.height, cam.actual().height);
      EXPECT_NE(f.pixels, nullptr);
      if (frames > 0) {
        EXPECT_GT(f.frame_id, last_id);
        EXPECT_GE(f.arrival_ns, last_arrival);
      }
      last_id = f.frame_id;
      last_arrival = f.arrival_ns;
      ++frames;
    }
    EXPECT_GT(frames, 0) << path << ": no frame in 30 tries";
    EXPECT_TRUE(cam.Stop());
    cam.Close();
    return;
  }
  if (named) FAIL() << "YUBI_V4L2_DEVICE=" << env << " cannot stream: " << reasons;
  GTEST_SKIP() << "no V4L2 device: none of the /dev/video* nodes can stream here: " << reasons;
}

// ---- The camera state table ------------------------------------------------------------------
//
// The conformance suite of camera.h through V4l2Camera's own code on the scripted device (open and
// capability checks, format negotiation, the mapped pool, stream on and off, DQBUF/QBUF), with
// loss as the device vanishing (every descriptor dead: ENODEV) and coming back. A camera that
// cannot open goes through the real system calls (libv4l2) on /dev/null, which is no V4L2 device.
class V4l2Backend : public ConformanceBackend {
 public:
  std::unique_ptr<Camera> Make() override {
    dev_ = std::make_shared<FakeDevice>();
    for (uint32_t k = 0; k < 200; ++k) {
      FakeDevice::ScriptedFrame f;
      f.sequence = k;
      f.timestamp_ns = 1000000000LL + k * 10000000LL;
      f.data.assign(64 * 48, static_cast<uint8_t>(k));
      dev_->frames.push_back(std::move(f));
    }
    return std::make_unique<V4l2Camera>("v4l2cam", dev_->path, dev_);
  }
  CameraSettings Settings() const override {
    CameraSettings s;
    s.format = PixelFormat::kMono8;
    s.width = 64;
    s.height = 48;
    s.buffer_count = 4;
    return s;
  }
  std::unique_ptr<Camera> MakeUnopenable() override {
    return std::make_unique<V4l2Camera>("v4l2null", "/dev/null");
  }
  bool Unplug(Camera*) override {
    dev_->Unplug();
    return true;
  }
  void Replug(Camera*) override { dev_->Replug(); }

 private:
  std::shared_ptr<FakeDevice> dev_;
};

INSTANTIATE_TEST_SUITE_P(V4l2, CameraConformance,
                         ::testing::Values(ConformanceCase{
                             "v4l2", [] { return std::make_unique<V4l2Backend>(); }}),
                         ConformanceCaseName);

}  // namespace
}  // namespace yubi

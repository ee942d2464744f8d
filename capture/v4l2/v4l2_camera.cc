#include "capture/v4l2/v4l2_camera.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>
#include <system_error>
#include <utility>

namespace yubi {
namespace {

// Errors after which the descriptor is useless: the device was unplugged (ENODEV), its node went
// away (ENXIO) or the driver gave up on the hardware (EIO).
bool IsGone(int err) { return err == ENODEV || err == ENXIO || err == EIO; }

std::string ErrnoText(int err) { return std::error_code(err, std::generic_category()).message(); }

std::string FourccName(uint32_t fourcc) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    s += (c >= 0x20 && c < 0x7f) ? c : '.';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

uint32_t FourccFor(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMono8:
      return V4L2_PIX_FMT_GREY;
    case PixelFormat::kMono16:
      return V4L2_PIX_FMT_Y16;
    case PixelFormat::kYuyv:
      return V4L2_PIX_FMT_YUYV;
    case PixelFormat::kMjpeg:
      return V4L2_PIX_FMT_MJPEG;
  }
  return V4L2_PIX_FMT_GREY;
}

bool FormatFromFourcc(uint32_t fourcc, PixelFormat* out) {
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY:
      *out = PixelFormat::kMono8;
      return true;
    case V4L2_PIX_FMT_Y16:  // little-endian, as ConvertToMono8 expects
      *out = PixelFormat::kMono16;
      return true;
    case V4L2_PIX_FMT_YUYV:
      *out = PixelFormat::kYuyv;
      return true;
    case V4L2_PIX_FMT_MJPEG:
    case V4L2_PIX_FMT_JPEG:  // some UVC drivers call their Motion-JPEG frames JPEG
      *out = PixelFormat::kMjpeg;
      return true;
    default:
      return false;
  }
}

// Bytes per pixel of an uncompressed format; 0 for MJPEG.
int BytesPerPixel(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMono8:
      return 1;
    case PixelFormat::kMono16:
    case PixelFormat::kYuyv:
      return 2;
    case PixelFormat::kMjpeg:
      return 0;
  }
  return 0;
}

// fps → the frame interval V4L2 asks for, as a reduced fraction of seconds (drivers pick the
// nearest interval they have; UVC converts it to units of 100 ns).
v4l2_fract FrameInterval(double fps) {
  const int64_t den =
      std::clamp<int64_t>(std::llround(fps * 1000.0), 1, std::numeric_limits<uint32_t>::max());
  const int64_t num = 1000;
  const int64_t g = std::gcd(num, den);
  return v4l2_fract{static_cast<uint32_t>(num / g), static_cast<uint32_t>(den / g)};
}

// Puts a value on a control's grid: within [minimum, maximum] and on a multiple of `step`.
int64_t ClampToControl(const v4l2_queryctrl& q, int64_t v) {
  v = std::clamp<int64_t>(v, q.minimum, q.maximum);
  if (q.step > 1) {
    const int64_t steps = std::llround(static_cast<double>(v - q.minimum) / q.step);
    v = std::min<int64_t>(q.minimum + steps * q.step, q.maximum);
  }
  return v;
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

std::string SizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

V4l2Camera::V4l2Camera(std::string name, std::string device_path, std::shared_ptr<V4l2Io> io)
    : Camera(std::move(name)), device_path_(std::move(device_path)), io_(std::move(io)) {}

V4l2Camera::~V4l2Camera() { Close(); }

std::string V4l2Camera::Describe(const std::string& what, int err) const {
  std::string m = name_ + " (" + device_path_ + "): " + what;
  if (err != 0) m += ": " + ErrnoText(err);
  return m;
}

Status V4l2Camera::Fail(const std::string& what, int err) {
  std::string m = Describe(what, err);
  if (IsGone(err)) {
    MarkLost();
    m += " (device lost)";
    last_error_ = m;
  }
  return Status::Error(m);
}

GrabStatus V4l2Camera::LoseStream(const std::string& what, int err) {
  held_buffer_ = -1;  // nothing goes back to a device that is gone
  last_error_ = Describe(what, err) + " (device lost)";
  return GrabStatus::kLost;
}

int V4l2Camera::Xioctl(unsigned long request, void* arg) {
  for (;;) {
    if (io_->Ioctl(fd_, request, arg) != -1) return 0;
    if (errno != EINTR) return errno;
  }
}

// ---- Open ----------------------------------------------------------------------------------

Status V4l2Camera::DoOpen() {
  // Non-blocking: Grab waits in poll() with its own timeout rather than inside VIDIOC_DQBUF.
  const int fd = io_->Open(device_path_.c_str(), O_RDWR | O_NONBLOCK);
  if (fd < 0) {
    const int err = errno;
    // libv4l2 answers ENOTTY when the node is not a V4L2 device at all.
    return Status::Error(
        Describe(err == ENOTTY ? "cannot open (not a V4L2 device)" : "cannot open", err));
  }
  fd_ = fd;

  v4l2_capability cap{};
  if (const int err = Xioctl(VIDIOC_QUERYCAP, &cap)) {
    CloseDevice();
    return Status::Error(Describe("VIDIOC_QUERYCAP failed (not a V4L2 device?)", err));
  }
  // device_caps describes this node; capabilities the whole physical device.
  const uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  const std::string card(reinterpret_cast<const char*>(cap.card),
                         strnlen(reinterpret_cast<const char*>(cap.card), sizeof(cap.card)));
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
    CloseDevice();
    return Status::Error(Describe(
        std::string("'") + card + "' is not a video capture device" +
            ((caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) ? " (multi-planar capture is not supported)"
                                                    : " (a metadata or output node?)"),
        0));
  }
  if (!(caps & V4L2_CAP_STREAMING)) {
    CloseDevice();
    return Status::Error(Describe("'" + card + "' does not support streaming I/O", 0));
  }
  notes_.clear();
  last_error_.clear();
  return Status::Ok();
}

// ---- Configure -----------------------------------------------------------------------------

Status V4l2Camera::DoConfigure(const CameraSettings& settings) {
  if (settings.width < 0 || settings.height < 0) {
    return Status::Error(Describe("width and height must be >= 0 (0: the device's default)", 0));
  }
  if (settings.fps < 0) {
    return Status::Error(Describe("fps must be >= 0 (0: the device's rate)", 0));
  }
  if (settings.buffer_count < 2) {
    // One buffer backs the frame the caller holds; with no other the driver has nowhere to write.
    return Status::Error(Describe("buffer_count must be at least 2", 0));
  }
  if (settings.mono16_shift < 0 || settings.mono16_shift > 15) {
    return Status::Error(Describe("mono16_shift must be in [0, 15]", 0));
  }
  if (settings.trigger != TriggerMode::kFreeRun) {
    return Status::Error(Describe(
        "V4L2 cameras run free only; software and hardware triggers are not supported", 0));
  }

  // A new format is refused (EBUSY) while the driver holds buffers: give the old pool back first.
  ReleaseBuffers(true);
  notes_.clear();
  actual_ = CameraSettings{};
  actual_.mono16_shift = settings.mono16_shift;
  actual_.trigger = TriggerMode::kFreeRun;
  actual_.trigger_line = "";

  Status s = NegotiateFormat(settings);
  if (s) s = NegotiateFrameRate(settings);
  if (s) s = SetControls(settings);
  if (s) s = AllocateBuffers(settings.buffer_count);
  if (!s) {
    ReleaseBuffers(!lost_marked());  // a lost device takes its buffers with it
    actual_ = CameraSettings{};
    return s;
  }
  if (settings.offset_x != 0 || settings.offset_y != 0) {
    notes_.push_back("region-of-interest offset is not supported over V4L2; ignored");
  }
  if (settings.packet_size != 0) {
    notes_.push_back("packet_size applies to GigE Vision only; ignored");
  }
  return Status::Ok();
}

Status V4l2Camera::NegotiateFormat(const CameraSettings& s) {
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  // Start from the current format so that a size of 0 keeps the device's own.
  if (const int err = Xioctl(VIDIOC_G_FMT, &fmt)) return Fail("VIDIOC_G_FMT", err);
  const uint32_t want = FourccFor(s.format);
  if (s.width > 0) fmt.fmt.pix.width = static_cast<uint32_t>(s.width);
  if (s.height > 0) fmt.fmt.pix.height = static_cast<uint32_t>(s.height);
  fmt.fmt.pix.pixelformat = want;
  // Progressive frames: separate fields would halve the vertical resolution markers are found at.
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  fmt.fmt.pix.bytesperline = 0;  // the driver chooses its row padding
  fmt.fmt.pix.sizeimage = 0;
  const std::string asked =
      FourccName(want) + " " + SizeText(fmt.fmt.pix.width, fmt.fmt.pix.height);
  if (const int err = Xioctl(VIDIOC_S_FMT, &fmt)) return Fail("VIDIOC_S_FMT " + asked, err);

  const uint32_t got = fmt.fmt.pix.pixelformat;
  const int w = static_cast<int>(fmt.fmt.pix.width);
  const int h = static_cast<int>(fmt.fmt.pix.height);
  PixelFormat format;
  if (!FormatFromFourcc(got, &format)) {
    return Status::Error(Describe("asked for " + asked + ", the device offers " + FourccName(got) +
                                      " instead, which yubi cannot use (supported: GREY, Y16, "
                                      "YUYV, MJPG)",
                                  0));
  }
  if (w <= 0 || h <= 0) {
    return Status::Error(Describe("VIDIOC_S_FMT returned an empty size " + SizeText(w, h), 0));
  }
  if (format != s.format) {
    notes_.push_back("asked for " + FourccName(want) + ", the device delivers " + FourccName(got));
  }
  if ((s.width > 0 && w != s.width) || (s.height > 0 && h != s.height)) {
    notes_.push_back("asked for " + SizeText(s.width, s.height) + ", the device delivers " +
                     SizeText(w, h));
  }
  const int bpp = BytesPerPixel(format);
  stride_ = static_cast<int>(fmt.fmt.pix.bytesperline);
  if (bpp > 0 && stride_ < w * bpp) stride_ = w * bpp;  // some drivers leave bytesperline at 0
  if (bpp == 0) stride_ = 0;                            // compressed: no rows
  // Shorter than this the frame cannot hold every row (a truncated transfer); MJPEG frames vary in
  // size, and the decoder judges them.
  min_frame_bytes_ =
      bpp > 0 ? static_cast<size_t>(stride_) * (h - 1) + static_cast<size_t>(w) * bpp : 1;
  fourcc_ = got;
  actual_.width = w;
  actual_.height = h;
  actual_.format = format;
  return Status::Ok();
}

Status V4l2Camera::NegotiateFrameRate(const CameraSettings& s) {
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (const int err = Xioctl(VIDIOC_G_PARM, &parm)) {
    if (IsGone(err)) return Fail("VIDIOC_G_PARM", err);
    if (s.fps > 0) notes_.push_back("the device does not report or set its frame rate");
    actual_.fps = 0;
    return Status::Ok();
  }
  if (s.fps > 0) {
    if (!(parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
      notes_.push_back("the device cannot set its frame rate");
    } else {
      parm.parm.capture.timeperframe = FrameInterval(s.fps);
      if (const int err = Xioctl(VIDIOC_S_PARM, &parm)) {
        if (IsGone(err)) return Fail("VIDIOC_S_PARM", err);
        notes_.push_back("cannot set the frame rate: " + ErrnoText(err));
      }
      // Read back what the driver chose (the nearest interval it has).
      parm = v4l2_streamparm{};
      parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (const int err = Xioctl(VIDIOC_G_PARM, &parm)) {
        if (IsGone(err)) return Fail("VIDIOC_G_PARM", err);
        parm.parm.capture.timeperframe = v4l2_fract{0, 0};
      }
    }
  }
  const v4l2_fract& t = parm.parm.capture.timeperframe;
  actual_.fps = (t.numerator > 0 && t.denominator > 0)
                    ? static_cast<double>(t.denominator) / t.numerator
                    : 0.0;
  if (s.fps > 0 && std::abs(actual_.fps - s.fps) > 0.01 * s.fps) {
    notes_.push_back("asked for " + Num(s.fps) + " fps, the device runs at " +
                     (actual_.fps > 0 ? Num(actual_.fps) + " fps" : "an unknown rate"));
  }
  return Status::Ok();
}

Status V4l2Camera::SetControl(uint32_t id, const char* label, uint32_t auto_id,
                              int32_t manual_value, bool want, int64_t value, bool* present,
                              int64_t* actual) {
  *present = false;
  v4l2_queryctrl q{};
  q.id = id;
  if (const int err = Xioctl(VIDIOC_QUERYCTRL, &q)) {
    if (IsGone(err)) return Fail(std::string("VIDIOC_QUERYCTRL ") + label, err);
    if (want)
      notes_.push_back(std::string("the device has no ") + label + " control; left as it is");
    return Status::Ok();  // EINVAL: no such control
  }
  if (q.flags & V4L2_CTRL_FLAG_DISABLED) {
    if (want)
      notes_.push_back(std::string("the device has no ") + label + " control; left as it is");
    return Status::Ok();
  }
  *present = true;
  if (want) {
    if (q.flags & V4L2_CTRL_FLAG_READ_ONLY) {
      notes_.push_back(std::string(label) + " is read-only on this device; left as it is");
    } else {
      if (auto_id != 0) {
        // An automatic mode ignores (or rejects) manual values: switch it off first when present.
        v4l2_queryctrl qa{};
        qa.id = auto_id;
        const int qerr = Xioctl(VIDIOC_QUERYCTRL, &qa);
        if (IsGone(qerr)) return Fail(std::string("VIDIOC_QUERYCTRL automatic ") + label, qerr);
        if (qerr == 0 && !(qa.flags & V4L2_CTRL_FLAG_DISABLED)) {
          v4l2_control c{auto_id, manual_value};
          if (const int err = Xioctl(VIDIOC_S_CTRL, &c)) {
            if (IsGone(err)) return Fail(std::string("VIDIOC_S_CTRL automatic ") + label, err);
            notes_.push_back(std::string("cannot switch automatic ") + label +
                             " off: " + ErrnoText(err));
          }
        }
      }
      const int64_t v = ClampToControl(q, value);
      if (v != value) {
        notes_.push_back(std::string(label) + " " + std::to_string(value) + " is outside [" +
                         std::to_string(q.minimum) + ", " + std::to_string(q.maximum) + "] (step " +
                         std::to_string(q.step) + "); using " + std::to_string(v));
      }
      v4l2_control c{id, static_cast<int32_t>(v)};
      if (const int err = Xioctl(VIDIOC_S_CTRL, &c)) {
        if (IsGone(err)) return Fail(std::string("VIDIOC_S_CTRL ") + label, err);
        notes_.push_back(std::string("cannot set ") + label + ": " + ErrnoText(err));
      }
    }
  }
  v4l2_control c{id, 0};
  if (const int err = Xioctl(VIDIOC_G_CTRL, &c)) {
    if (IsGone(err)) return Fail(std::string("VIDIOC_G_CTRL ") + label, err);
    *present = false;  // write-only or unreadable: nothing to report
    return Status::Ok();
  }
  *actual = c.value;
  return Status::Ok();
}

Status V4l2Camera::SetControls(const CameraSettings& s) {
  bool present = false;
  int64_t value = 0;
  // V4L2_CID_EXPOSURE_ABSOLUTE counts in units of 100 µs.
  Status st = SetControl(V4L2_CID_EXPOSURE_ABSOLUTE, "exposure", V4L2_CID_EXPOSURE_AUTO,
                         V4L2_EXPOSURE_MANUAL, s.exposure_us > 0,
                         std::llround(s.exposure_us / 100.0), &present, &value);
  if (!st) return st;
  actual_.exposure_us = present ? static_cast<double>(value) * 100.0 : 0.0;

  // V4L2 gives gain no unit: the raw control value stands in for dB (see the header).
  st = SetControl(V4L2_CID_GAIN, "gain", V4L2_CID_AUTOGAIN, 0, s.gain_db >= 0,
                  std::llround(s.gain_db), &present, &value);
  if (!st) return st;
  if (s.gain_db >= 0 && present) {
    notes_.push_back("V4L2 gain has no unit: gain_db was written as the raw control value");
  }
  actual_.gain_db = present ? static_cast<double>(value) : -1.0;
  return Status::Ok();
}

Status V4l2Camera::AllocateBuffers(int count) {
  v4l2_requestbuffers req{};
  req.count = static_cast<uint32_t>(count);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (const int err = Xioctl(VIDIOC_REQBUFS, &req)) {
    return Fail(err == EINVAL ? "VIDIOC_REQBUFS: memory-mapped streaming is not supported"
                              : "VIDIOC_REQBUFS",
                err);
  }
  driver_has_buffers_ = true;
  if (req.count == 0) return Status::Error(Describe("VIDIOC_REQBUFS granted no buffers", 0));
  if (req.count != static_cast<uint32_t>(count)) {
    notes_.push_back("asked for " + std::to_string(count) + " buffers, the driver granted " +
                     std::to_string(req.count));
  }
  buffers_.reserve(req.count);
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (const int err = Xioctl(VIDIOC_QUERYBUF, &b)) {
      return Fail("VIDIOC_QUERYBUF " + std::to_string(i), err);
    }
    if (b.length < min_frame_bytes_) {
      return Status::Error(Describe("buffer " + std::to_string(i) + " holds " +
                                        std::to_string(b.length) + " bytes, a frame needs " +
                                        std::to_string(min_frame_bytes_),
                                    0));
    }
    void* p = io_->Mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_,
                        static_cast<off_t>(b.m.offset));
    if (p == MAP_FAILED) {
      const int err = errno;
      return Fail("mmap of buffer " + std::to_string(i), err);
    }
    buffers_.push_back(MappedBuffer{p, b.length});
  }
  actual_.buffer_count = static_cast<int>(req.count);
  // The one conversion target, reused by every frame until the next Configure.
  mono8_.assign(static_cast<size_t>(actual_.width) * actual_.height, 0);
  return Status::Ok();
}

void V4l2Camera::ReleaseBuffers(bool release_driver) {
  for (const MappedBuffer& b : buffers_) io_->Munmap(b.start, b.length);
  buffers_.clear();
  held_buffer_ = -1;
  if (release_driver && driver_has_buffers_ && fd_ >= 0) {
    v4l2_requestbuffers req{};
    req.count = 0;
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    Xioctl(VIDIOC_REQBUFS, &req);  // best effort: closing the descriptor frees them as well
  }
  driver_has_buffers_ = false;
  mono8_.clear();
  mono8_.shrink_to_fit();
}

// ---- Streaming -----------------------------------------------------------------------------

int V4l2Camera::QueueBuffer(uint32_t index) {
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = index;
  return Xioctl(VIDIOC_QBUF, &b);
}

Status V4l2Camera::DoStart() {
  held_buffer_ = -1;
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  for (uint32_t i = 0; i < buffers_.size(); ++i) {
    if (const int err = QueueBuffer(i)) {
      Xioctl(VIDIOC_STREAMOFF, &type);  // takes back the buffers queued so far
      return Fail("VIDIOC_QBUF " + std::to_string(i), err);
    }
  }
  if (const int err = Xioctl(VIDIOC_STREAMON, &type)) {
    Xioctl(VIDIOC_STREAMOFF, &type);
    return Fail("VIDIOC_STREAMON", err);
  }
  last_error_.clear();
  return Status::Ok();
}

GrabStatus V4l2Camera::DoGrab(int timeout_ms, Frame* frame) {
  // The previous frame's buffer goes back only now: until this call the caller was reading it.
  if (held_buffer_ >= 0) {
    const int index = std::exchange(held_buffer_, -1);
    if (const int err = QueueBuffer(static_cast<uint32_t>(index))) {
      // Any failure leaves the pool a buffer short for good; only reopening restores it.
      return LoseStream("VIDIOC_QBUF " + std::to_string(index), err);
    }
  }

  const int64_t deadline = timeout_ms < 0 ? std::numeric_limits<int64_t>::max()
                                          : MonotonicNs() + int64_t{timeout_ms} * 1'000'000;
  bool poll_error = false;
  v4l2_buffer buf{};
  for (;;) {
    buf = v4l2_buffer{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    const int err = Xioctl(VIDIOC_DQBUF, &buf);
    if (err == 0) break;
    if (err != EAGAIN) return LoseStream("VIDIOC_DQBUF", err);
    // poll() said the device is in error yet nothing can be dequeued: it will not recover.
    if (poll_error) return LoseStream("poll reports an error and no frame comes", 0);
    int wait_ms = -1;
    if (timeout_ms >= 0) {
      const int64_t left_ns = deadline - MonotonicNs();
      if (left_ns <= 0) return GrabStatus::kTimeout;
      wait_ms = static_cast<int>((left_ns + 999'999) / 1'000'000);
    }
    pollfd p{fd_, POLLIN, 0};
    const int r = io_->Poll(&p, 1, wait_ms);
    if (r < 0) {
      const int perr = errno;
      if (perr == EINTR) continue;
      return LoseStream("poll", perr);
    }
    if (r == 0) return GrabStatus::kTimeout;
    if (p.revents & (POLLERR | POLLHUP | POLLNVAL)) poll_error = true;
  }
  const int64_t arrival_ns = MonotonicNs();  // before the conversion, as close to arrival as we get

  if (buf.index >= buffers_.size()) {
    return LoseStream("VIDIOC_DQBUF returned buffer " + std::to_string(buf.index) + " of " +
                          std::to_string(buffers_.size()),
                      0);
  }
  const MappedBuffer& mb = buffers_[buf.index];
  const size_t bytes = std::min<size_t>(buf.bytesused, mb.length);
  const bool ok =
      !(buf.flags & V4L2_BUF_FLAG_ERROR) && bytes >= min_frame_bytes_ &&
      ConvertToMono8(actual_.format, static_cast<const uint8_t*>(mb.start), bytes, actual_.width,
                     actual_.height, stride_, actual_.mono16_shift, mono8_.data());
  if (!ok) {
    // Damaged or short: drop it, but give the buffer straight back so the pool stays full.
    ++incomplete_frames_;
    if (const int err = QueueBuffer(buf.index)) {
      return LoseStream("VIDIOC_QBUF " + std::to_string(buf.index), err);
    }
    return GrabStatus::kIncomplete;
  }
  held_buffer_ = static_cast<int>(buf.index);

  frame->camera = index_;
  frame->frame_id = buf.sequence;
  // A monotonic buffer timestamp is CLOCK_MONOTONIC taken by the driver at capture, the same clock
  // as arrival_ns; "copy" or "unknown" timestamps are in no clock we can compare with.
  frame->device_timestamp_ns =
      (buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
          ? int64_t{buf.timestamp.tv_sec} * 1'000'000'000 + int64_t{buf.timestamp.tv_usec} * 1'000
          : kNoTimestamp;
  frame->arrival_ns = arrival_ns;
  frame->width = actual_.width;
  frame->height = actual_.height;
  frame->stride = actual_.width;
  frame->pixels = mono8_.data();
  return GrabStatus::kFrame;
}

Status V4l2Camera::DoStop() {
  held_buffer_ = -1;  // STREAMOFF takes every buffer back from the driver and from us
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (const int err = Xioctl(VIDIOC_STREAMOFF, &type)) return Fail("VIDIOC_STREAMOFF", err);
  return Status::Ok();
}

// ---- Close and Reopen ----------------------------------------------------------------------

void V4l2Camera::CloseDevice() {
  // The driver's buffers are freed with the last close; only our mappings need undoing.
  ReleaseBuffers(false);
  if (fd_ >= 0) io_->Close(fd_);
  fd_ = -1;
}

void V4l2Camera::DoClose() {
  if (fd_ >= 0 && state() == CameraState::kStreaming) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Xioctl(VIDIOC_STREAMOFF, &type);
  }
  CloseDevice();
}

Status V4l2Camera::DoReopen(const CameraSettings& settings) {
  // The old descriptor stays dead even when the device comes back: start from a fresh one.
  CloseDevice();
  Status s = DoOpen();
  if (s) s = DoConfigure(settings);
  if (!s) CloseDevice();
  return s;
}

}  // namespace yubi

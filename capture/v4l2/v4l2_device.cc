#include "capture/v4l2/v4l2_device.h"

#include <fcntl.h>
#include <libv4l2.h>
#include <unistd.h>

#include <cerrno>

namespace yubi {
namespace {

class SystemIo final : public V4l2Io {
 public:
  int Open(const char* path, int flags) override {
    // v4l2_open() is open() + v4l2_fd_open(fd, 0); doing the two steps here lets us pass
    // V4L2_DISABLE_CONVERSION (see the header for why).
    const int fd = ::open(path, flags | O_CLOEXEC);
    if (fd < 0) return -1;
    if (v4l2_fd_open(fd, V4L2_DISABLE_CONVERSION) < 0) {
      const int err = errno;
      ::close(fd);
      errno = err;
      return -1;
    }
    return fd;
  }
  int Close(int fd) override { return v4l2_close(fd); }
  int Ioctl(int fd, unsigned long request, void* arg) override {
    return v4l2_ioctl(fd, request, arg);
  }
  void* Mmap(void* addr, size_t length, int prot, int flags, int fd, off_t offset) override {
    return v4l2_mmap(addr, length, prot, flags, fd, static_cast<int64_t>(offset));
  }
  int Munmap(void* addr, size_t length) override { return v4l2_munmap(addr, length); }
  int Poll(pollfd* fds, nfds_t nfds, int timeout_ms) override {
    return ::poll(fds, nfds, timeout_ms);
  }
};

}  // namespace

std::shared_ptr<V4l2Io> SystemV4l2Io() {
  static const std::shared_ptr<V4l2Io> io = std::make_shared<SystemIo>();
  return io;
}

}  // namespace yubi

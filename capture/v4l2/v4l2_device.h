#pragma once

#include <poll.h>
#include <sys/types.h>

#include <cstddef>
#include <memory>

namespace yubi {

// The system calls the V4L2 backend makes, behind one seam so that tests can stand in a scripted
// device (this machine and CI have no video devices). Each call behaves like its POSIX namesake:
// failure is -1 (MAP_FAILED for Mmap) with errno set, so the caller handles the fake and the real
// device the same way. Arguments and results are those of open(2), ioctl(2), mmap(2), munmap(2),
// poll(2) (timeout in milliseconds, negative: wait forever) and close(2).
//
// Thread context: an implementation must allow calls on different file descriptors from different
// threads (one camera per thread); one descriptor is used by one thread at a time.
class V4l2Io {
 public:
  virtual ~V4l2Io() = default;

  virtual int Open(const char* path, int flags) = 0;
  virtual int Close(int fd) = 0;
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* Mmap(void* addr, size_t length, int prot, int flags, int fd, off_t offset) = 0;
  virtual int Munmap(void* addr, size_t length) = 0;
  virtual int Poll(pollfd* fds, nfds_t nfds, int timeout_ms) = 0;
};

// The real devices, through libv4l2 (which also loads libv4l plugins, e.g. the one that lets
// multi-planar devices be used through the single-planar API). libv4l2's format emulation is turned
// off: yubi wants the sensor's raw pixels, not software white balance, gamma or flipping applied to
// the marker intensities. Shared: it holds no per-device state of its own.
std::shared_ptr<V4l2Io> SystemV4l2Io();

}  // namespace yubi

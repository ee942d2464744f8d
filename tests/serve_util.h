#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "calibration/rig.h"
#include "tests/cli_util.h"

namespace yubi::testing {

// A yubi serve process of the test's own, on ports of its own.
class ServeProcess {
 public:
  ServeProcess(const std::vector<std::string>& args, int port) : port_(port) {
    pub_ = "tcp://127.0.0.1:" + std::to_string(port);
    ctl_ = "tcp://127.0.0.1:" + std::to_string(port + 1);
    log_ = std::filesystem::temp_directory_path() /
           ("yubi_serve_" + std::to_string(getpid()) + "_" + std::to_string(port) + ".log");
    pid_ = fork();
    if (pid_ == 0) {
      std::vector<std::string> all = {Yubi(), "serve", "--quiet", "--pub", pub_, "--ctl", ctl_};
      all.insert(all.end(), args.begin(), args.end());
      // No viewer unless the test asks for one: its port stays free.
      if (std::find(args.begin(), args.end(), "--http") == args.end())
        all.insert(all.end(), {"--http", "off"});
      std::vector<char*> argv;
      for (auto& a : all) argv.push_back(a.data());
      argv.push_back(nullptr);
      FILE* f = fopen(log_.c_str(), "w");
      dup2(fileno(f), 1);
      dup2(fileno(f), 2);
      execv(argv[0], argv.data());
      _exit(127);
    }
  }
  ~ServeProcess() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    std::filesystem::remove(log_);
  }
  const std::string& pub() const { return pub_; }
  const std::string& ctl() const { return ctl_; }
  pid_t pid() const { return pid_; }
  void Signal(int sig) { kill(pid_, sig); }
  // Waits for the process to exit; returns its exit code (or -signal), or -1000 on timeout.
  int Wait(double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1000;
  }
  std::string Log() const {
    std::ifstream in(log_);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }

 private:
  int port_;
  pid_t pid_ = -1;
  bool exited_ = false;
  std::string pub_, ctl_;
  std::filesystem::path log_;
};

// The demo rig at half resolution (same geometry), written into dir; returns its path.
inline std::string HalfDemoRig(const std::filesystem::path& dir) {
  const Rig rig = Rig::Load(Configs() + "/demo_rig.yaml").Scaled(0.5);
  const std::string path = (dir / "rig.yaml").string();
  rig.Save(path);
  return path;
}

// A session config on that rig: the demo's world and files, with extra YAML appended.
inline std::string TestConfig(const std::filesystem::path& dir, const std::string& extra = "",
                              const std::string& name = "config.yaml", double fps = 120) {
  HalfDemoRig(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path) << "format: yubi.config/1\n"
                      << "rig: rig.yaml\n"
                      << "marker_set: " << Configs() << "/markersets/two_finger.yaml\n"
                      << "model: " << Configs() << "/models/noda-table1.yaml\n"
                      << "fps: " << fps << "\n"
                      << "detection: {threshold: 40, min_area: 1}\n"
                      << extra;
  return path;
}

}  // namespace yubi::testing

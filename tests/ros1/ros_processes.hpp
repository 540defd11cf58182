#pragma once
// Processes a ROS test starts (roscore, the node) and the environment they share: a free
// master port and ROS_HOME / ROS_LOG_DIR under the test's own folder. Every process runs in its
// own process group, which stop() and the destructor end (SIGINT, then SIGKILL), failure or not.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

namespace minemap::test {

// A TCP port nothing listens on now (the kernel's choice).
inline int free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t length = sizeof address;
  ::bind(s, reinterpret_cast<sockaddr*>(&address), sizeof address);
  ::getsockname(s, reinterpret_cast<sockaddr*>(&address), &length);
  ::close(s);
  return ntohs(address.sin_port);
}

// The environment every ROS process of the test inherits (this one included).
inline void use_private_master(int port, const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir / "ros_home");
  std::filesystem::create_directories(dir / "ros_log");
  ::setenv("ROS_MASTER_URI", ("http://127.0.0.1:" + std::to_string(port)).c_str(), 1);
  ::setenv("ROS_IP", "127.0.0.1", 1);
  ::setenv("ROS_HOME", (dir / "ros_home").c_str(), 1);
  ::setenv("ROS_LOG_DIR", (dir / "ros_log").c_str(), 1);
}

class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& argv, const std::filesystem::path& log) {
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::setpgid(0, 0);
      const std::string out = log.string();
      if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(out.c_str(), "a", stderr)) {
        std::_Exit(126);
      }
      ::execvp(args[0], args.data());
      std::_Exit(127);
    }
    ::setpgid(pid_, pid_);  // also here, so that a signal sent at once reaches the group
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ~ChildProcess() { stop(std::chrono::seconds(10)); }

  [[nodiscard]] bool running() {
    if (pid_ <= 0 || exited_) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      exited_ = true;
      status_ = status;
    }
    return !exited_;
  }
  // SIGINT to the group, up to grace for the process to exit, then SIGKILL to the group.
  // Returns the exit status (-1 when killed).
  int stop(std::chrono::milliseconds grace) {
    if (pid_ <= 0) return -1;
    if (running()) {
      ::kill(-pid_, SIGINT);
      const auto until = std::chrono::steady_clock::now() + grace;
      while (running() && std::chrono::steady_clock::now() < until) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    }
    ::kill(-pid_, SIGKILL);  // what is left of the group (roscore's rosmaster and rosout)
    if (running()) {
      int status = 0;
      ::waitpid(pid_, &status, 0);
      exited_ = true;
      status_ = status;
    }
    pid_ = -1;
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : -1;
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = 0;
};

}  // namespace minemap::test

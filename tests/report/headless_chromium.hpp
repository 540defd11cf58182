#pragma once
// Runs Debian's chromium headless on a local page in its own process group, with a private
// profile and a deadline: on return no chromium process of the run is left.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace minemap::test {

// MINEMAP_CHROMIUM, else /usr/bin/chromium; nullopt when neither is an executable.
inline std::optional<std::filesystem::path> find_chromium() {
  const char* chosen = std::getenv("MINEMAP_CHROMIUM");
  const std::filesystem::path path = chosen ? chosen : "/usr/bin/chromium";
  if (::access(path.c_str(), X_OK) != 0) return std::nullopt;
  return path;
}

struct BrowserRun {
  int exit_code = -1;
  bool timed_out = false;
  bool group_left_behind = false;  // a process of the run outlived it (then killed)
  std::string dom;                 // stdout: the DOM after the virtual time budget
  std::string log;                 // stderr: chromium's log, CONSOLE lines included
};

inline std::string slurp(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Loads page in headless chromium (software WebGL), dumps its DOM and writes a screenshot of
// a window_width x window_height viewport to screenshot.
inline BrowserRun run_headless_chromium(const std::filesystem::path& chromium,
                                        const std::filesystem::path& page,
                                        const std::filesystem::path& screenshot,
                                        const std::filesystem::path& work_dir, int window_width,
                                        int window_height, std::chrono::seconds deadline) {
  const std::vector<std::string> arguments = {
      chromium.string(),
      "--headless=new",
      "--no-sandbox",
      "--no-first-run",
      "--disable-extensions",
      "--disable-background-networking",
      "--use-angle=swiftshader",
      "--enable-unsafe-swiftshader",
      "--hide-scrollbars",
      "--user-data-dir=" + (work_dir / "profile").string(),
      "--window-size=" + std::to_string(window_width) + "," + std::to_string(window_height),
      "--virtual-time-budget=5000",
      "--enable-logging=stderr",
      "--v=0",
      "--screenshot=" + screenshot.string(),
      "--dump-dom",
      "file://" + std::filesystem::absolute(page).string()};
  std::vector<char*> argv;
  for (const std::string& a : arguments) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const std::string out_file = (work_dir / "stdout.txt").string();
  const std::string err_file = (work_dir / "stderr.txt").string();

  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&files, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&files, 2, err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attributes, 0);  // its own group, so all its children die with it
  pid_t pid = -1;
  const int spawned = posix_spawn(&pid, argv[0], &files, &attributes, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  posix_spawnattr_destroy(&attributes);
  BrowserRun run;
  if (spawned != 0) return run;

  const auto end = std::chrono::steady_clock::now() + deadline;
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > end) {
      run.timed_out = true;
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // Chromium's helpers exit just after it; give them a moment, then kill what is left.
  const auto grace_end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (::kill(-pid, 0) == 0 && std::chrono::steady_clock::now() < grace_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (::kill(-pid, 0) == 0) {
    run.group_left_behind = true;
    ::kill(-pid, SIGKILL);
  }
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.dom = slurp(out_file);
  run.log = slurp(err_file);
  return run;
}

}  // namespace minemap::test

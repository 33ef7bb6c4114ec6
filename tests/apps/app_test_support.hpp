#pragma once
// Helpers of the end-to-end tests of the `openmaster` commands (tests/apps): run the built
// executable and capture its output, read a session's summary.json, the per-channel payload
// digests of a recording, fresh output directories, and a child process with its own log.
// OPENMASTER_EXE is the built executable (tests/apps/CMakeLists.txt).

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace openmaster::app_test {

namespace fs = std::filesystem;

struct Result {
  int exit_code = -1;  // -1: did not start or did not exit normally
  std::string output;  // stdout and stderr, interleaved
};

// Runs a shell command to completion.
inline Result run(const std::string& command) {
  Result r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p) != nullptr) r.output += buf.data();
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// `openmaster ARGS` (ARGS already quoted for the shell).
inline Result openmaster(const std::string& args) {
  return run(std::string(OPENMASTER_EXE) + " " + args);
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A JSON file (summary.json, report.json); throws nlohmann::json::parse_error when it is not.
inline nlohmann::json load(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

// An empty path under the temporary directory: PREFIX_NAME, removed if it existed.
inline fs::path fresh_dir(const std::string& prefix, const std::string& name) {
  const fs::path d = fs::temp_directory_path() / (prefix + "_" + name);
  fs::remove_all(d);
  return d;
}

// Digest lines of `openmaster inspect` (topic, count, payload CRC per channel).
inline std::string digests(const fs::path& mcap) {
  const Result r = openmaster("inspect '" + mcap.string() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  std::string out;
  std::size_t pos = 0;
  while (pos < r.output.size()) {
    const std::size_t end = r.output.find('\n', pos);
    const std::string line = r.output.substr(pos, end - pos);
    if (line.find("/openmaster/") != std::string::npos) out += line + "\n";
    if (end == std::string::npos) break;
    pos = end + 1;
  }
  return out;
}

// A child `openmaster` process with stdout and stderr in `log`; killed (SIGKILL) on destruction
// if still running.
class Proc {
 public:
  Proc(const std::vector<std::string>& args, const fs::path& log) : log_(log) {
    pid_ = fork();
    if (pid_ == 0) {
      const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd < 0) _exit(126);
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      std::vector<std::string> all{OPENMASTER_EXE};
      all.insert(all.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (auto& a : all) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
  }
  ~Proc() {
    if (running()) {
      kill(pid_, SIGKILL);
      (void)wait_exit(5.0);
    }
  }
  Proc(const Proc&) = delete;
  Proc& operator=(const Proc&) = delete;

  [[nodiscard]] bool running() const { return pid_ > 0 && !exited_; }
  void signal(int sig) const { kill(pid_, sig); }
  // Exit code; -1 if killed by a signal; -2 if still running after timeout_s (then killed).
  int wait_exit(double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    int status = 0;
    while (true) {
      if (waitpid(pid_, &status, WNOHANG) == pid_) break;
      if (std::chrono::steady_clock::now() > deadline) {
        kill(pid_, SIGKILL);
        waitpid(pid_, &status, 0);
        exited_ = true;
        return -2;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    exited_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  [[nodiscard]] std::string log() const { return slurp(log_); }
  // Waits until the log contains every one of `needles` after offset `from`.
  bool wait_for(const std::vector<std::string>& needles, double timeout_s,
                std::size_t from = 0) const {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      const std::string l = log();
      bool all = l.size() > from;
      for (const auto& n : needles) all = all && l.find(n, from) != std::string::npos;
      if (all) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }
  // The first log line containing `needle`, waiting up to timeout_s ("" if none).
  [[nodiscard]] std::string wait_line(const std::string& needle, double timeout_s) const {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      const std::string l = log();
      const auto at = l.find(needle);
      if (at != std::string::npos) {
        const auto b = l.rfind('\n', at);
        const auto e = l.find('\n', at);
        if (e != std::string::npos) return l.substr(b == std::string::npos ? 0 : b + 1, e - b);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return "";
  }

 private:
  fs::path log_;
  pid_t pid_ = -1;
  bool exited_ = false;
};

}  // namespace openmaster::app_test

#pragma once
// Helpers of the end-to-end tests of the `openmaster` commands (tests/apps): run the built
// executable and capture its output, read a session's summary.json, the per-channel payload
// digests of a recording, fresh output directories, and a child process with its own log.
// OPENMASTER_EXE is the built executable (tests/apps/CMakeLists.txt).

#include <fcntl.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <time.h>
#include <algorithm>
#include <array>
#include <atomic>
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
  [[nodiscard]] pid_t pid() const { return pid_; }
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

// What the kernel says about one thread of a process (its /proc/PID/task/TID files): its
// scheduling policy and real-time priority, CPU time, time spent runnable but waiting for a CPU
// (run-queue wait, schedstat), voluntary and involuntary context switches, page faults. The
// difference of two readings tells where a thread's time went: a loop that did not wake for a
// while either ran (cpu), waited for a CPU another task held (run_delay, involuntary switches:
// outside the process), blocked (voluntary switches, major faults) or was not run at all
// (none of these: the machine below the kernel, e.g. the hypervisor).
struct ThreadSched {
  bool ok = false;  // the files were read
  int policy = -1;  // 0 SCHED_OTHER, 1 SCHED_FIFO, 2 SCHED_RR
  int rt_priority = -1;
  int64_t cpu_ns = 0, run_delay_ns = 0;
  int64_t voluntary = 0, involuntary = 0;
  int64_t minflt = 0, majflt = 0;
};

inline ThreadSched thread_sched(pid_t pid, pid_t tid) {
  ThreadSched t;
  const fs::path base = fs::path("/proc") / std::to_string(pid) / "task" / std::to_string(tid);
  const std::string stat = slurp(base / "stat");
  const std::string schedstat = slurp(base / "schedstat");
  const std::string status = slurp(base / "status");
  const auto paren = stat.rfind(')');
  if (paren == std::string::npos || schedstat.empty() || status.empty()) return t;
  // Fields after the command name, from field 3 (state): minflt is field 10, majflt 12,
  // rt_priority 40, policy 41 (proc(5)).
  std::istringstream in(stat.substr(paren + 2));
  std::vector<std::string> f;
  for (std::string x; in >> x;) f.push_back(x);
  if (f.size() < 39) return t;
  t.minflt = std::stoll(f[10 - 3]);
  t.majflt = std::stoll(f[12 - 3]);
  t.rt_priority = std::stoi(f[40 - 3]);
  t.policy = std::stoi(f[41 - 3]);
  std::istringstream ss(schedstat);
  ss >> t.cpu_ns >> t.run_delay_ns;
  auto field = [&](const std::string& key) -> int64_t {
    const auto at = status.find("\n" + key + ":");
    return at == std::string::npos ? -1 : std::stoll(status.substr(at + key.size() + 2));
  };
  t.voluntary = field("voluntary_ctxt_switches");
  t.involuntary = field("nonvoluntary_ctxt_switches");
  t.ok = true;
  return t;
}

// "policy SCHED_FIFO 10, cpu 3.1 s, run-queue wait 12.0 ms, switches 12000 voluntary / 40
// involuntary, faults 1 minor / 0 major" over the interval between two readings.
inline std::string sched_delta(const ThreadSched& a, const ThreadSched& b) {
  const char* pol = b.policy == 1 ? "SCHED_FIFO" : b.policy == 2 ? "SCHED_RR" : "SCHED_OTHER";
  std::ostringstream o;
  o << "policy " << pol << " " << b.rt_priority << ", cpu " << (b.cpu_ns - a.cpu_ns) * 1e-9
    << " s, run-queue wait " << (b.run_delay_ns - a.run_delay_ns) * 1e-6 << " ms, switches "
    << b.voluntary - a.voluntary << " voluntary / " << b.involuntary - a.involuntary
    << " involuntary, faults " << b.minflt - a.minflt << " minor / " << b.majflt - a.majflt
    << " major";
  return o.str();
}

// The machine's own stalls, measured beside a real-time process under test: one bare loop per
// CPU (pinned, at the given SCHED_FIFO priority where granted), doing nothing but sleeping to
// absolute 1 ms deadlines on CLOCK_MONOTONIC (as bench/timer_jitter does) and logging every
// wake-up later than 2 ms. A loop of the process under test that did not run for a while, at a
// time when one of these did not run either, was stalled by the machine (the kernel or the
// hypervisor below it), not by anything in its own process. Times are CLOCK_MONOTONIC ns, the
// clock of core::SteadyClock and so of every recorded time stamp.
class MachineStallWatch {
 public:
  struct Late {
    int cpu = -1;
    int64_t deadline_ns = 0, late_ns = 0;
  };
  explicit MachineStallWatch(int rt_priority) {
    const int cpus = std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, kMaxCpus);
    for (int c = 0; c < cpus; ++c) {
      threads_.emplace_back([this, c, rt_priority] { run(c, rt_priority); });
    }
  }
  ~MachineStallWatch() { stop(); }
  MachineStallWatch(const MachineStallWatch&) = delete;
  MachineStallWatch& operator=(const MachineStallWatch&) = delete;
  void stop() {
    stop_.store(true);
    for (auto& t : threads_) {
      if (t.joinable()) t.join();
    }
  }
  // After stop(): every late wake-up, and how many loops ran at the real-time priority.
  [[nodiscard]] std::vector<Late> late() const {
    std::vector<Late> all;
    for (const auto& l : logs_) all.insert(all.end(), l.begin(), l.end());
    return all;
  }
  [[nodiscard]] int realtime_loops() const { return realtime_.load(); }
  [[nodiscard]] int loops() const { return static_cast<int>(threads_.size()); }
  // The longest lateness of a wake-up due within [from_ns, to_ns].
  [[nodiscard]] Late worst_in(int64_t from_ns, int64_t to_ns) const {
    Late w;
    for (const Late& l : late()) {
      if (l.deadline_ns >= from_ns && l.deadline_ns <= to_ns && l.late_ns > w.late_ns) w = l;
    }
    return w;
  }

 private:
  static int64_t now_ns() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  }
  void run(int cpu, int rt_priority) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    (void)pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    sched_param sp{};
    sp.sched_priority = rt_priority;
    if (rt_priority > 0 && pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0) {
      realtime_.fetch_add(1);
    }
    std::vector<Late>& log = logs_[static_cast<std::size_t>(cpu)];
    log.reserve(4096);
    int64_t deadline = now_ns();
    while (!stop_.load(std::memory_order_relaxed)) {
      deadline += 1'000'000;
      timespec ts{};
      ts.tv_sec = static_cast<time_t>(deadline / 1'000'000'000);
      ts.tv_nsec = static_cast<long>(deadline % 1'000'000'000);
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
      const int64_t late = now_ns() - deadline;
      if (late > 2'000'000 && log.size() < log.capacity()) log.push_back({cpu, deadline, late});
      if (late > 1'000'000) deadline += (late / 1'000'000) * 1'000'000;  // skip lost slots
    }
  }
  static constexpr int kMaxCpus = 64;
  std::atomic<bool> stop_{false};
  std::atomic<int> realtime_{0};
  std::array<std::vector<Late>, kMaxCpus> logs_;
  std::vector<std::thread> threads_;
};

}  // namespace openmaster::app_test

// `openmaster sim --ui` end to end with a real browser and a real Foxglove-protocol client:
//  - the page (Playwright, Debian's Chromium, headless) against a running hands-on session:
//    the scene draws, joint angles change between two frames, "Engage right" changes the right
//    hand's state in the recording, and a mouse drag of the right handle moves the simulated
//    follower's tip by the motion scale times the drag, in the follower frame per the adapter's
//    alignment;
//  - a client that subscribes to everything and never reads costs the session no deadline
//    (its frames are dropped, the recording loses nothing, and the paced loops' lateness is no
//    worse than the machine's own, measured beside the session);
//  - issue 18's attack: a page of another origin and a same-origin client without the session
//    token publish e-stop and engage into a running session; neither takes effect, both are
//    counted in summary.json and recorded on /openmaster/live/commands. The page above commands
//    through the token in the URL the session printed.

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "../live/live_fixture_test.hpp"
#include "analysis/session_reader.hpp"
#include "app_test_support.hpp"
#include "link/messages.hpp"
#include "record/mcap_reader.hpp"

namespace openmaster {
namespace {

namespace fs = std::filesystem;
using live::live_test::run_command;
using nlohmann::json;

// A child process (sh -c 'exec CMD') with stdout+stderr on a pipe.
struct Child {
  pid_t pid = -1;
  FILE* out = nullptr;
  std::string text;  // everything read so far

  explicit Child(const std::string& cmd) {
    int fd[2];
    if (::pipe(fd) != 0) return;
    pid = ::fork();
    if (pid == 0) {
      ::dup2(fd[1], 1);
      ::dup2(fd[1], 2);
      ::close(fd[0]);
      ::close(fd[1]);
      ::execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(fd[1]);
    out = ::fdopen(fd[0], "r");
  }
  // Reads lines until one contains `needle`; returns that line ("" at end of output).
  std::string read_until(const std::string& needle) {
    std::array<char, 4096> buf{};
    while (out != nullptr && std::fgets(buf.data(), static_cast<int>(buf.size()), out)) {
      text += buf.data();
      const std::string line = buf.data();
      if (line.find(needle) != std::string::npos) return line;
    }
    return "";
  }
  int wait() {
    read_until("\x01never\x01");
    if (out != nullptr) std::fclose(out);
    out = nullptr;
    int status = 0;
    ::waitpid(pid, &status, 0);
    pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  ~Child() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      (void)wait();
    }
  }
};

// "http://127.0.0.1:PORT/?token=HEX" (the page URL with the session token) out of the session's
// "live view on ..." line.
std::string url_of(const std::string& line) {
  const auto a = line.find("http://");
  if (a == std::string::npos) return "";
  const auto b = line.find_first_of(" \n", a);
  return line.substr(a, b == std::string::npos ? b : b - a);
}

using app_test::load;

std::vector<double> numbers(const json& v) {
  std::vector<double> out;
  std::stringstream ss(v.get<std::string>());
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(std::stod(item));
  return out;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("openmaster_simui_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

std::string fmt_sub(int i) {
  return R"({"id":)" + std::to_string(i) + R"(,"channelId":)" + std::to_string(i) + "}";
}

// Index of the last sample at or before t.
std::size_t at_or_before(const std::vector<int64_t>& t_ns, int64_t t) {
  std::size_t i = 0;
  while (i + 1 < t_ns.size() && t_ns[i + 1] <= t) ++i;
  return i;
}

// A Foxglove WebSocket client that subscribes to every channel and then never reads: a raw
// socket with a small receive buffer (so the kernel absorbs little), the WebSocket handshake
// with foxglove.websocket.v1, one masked text frame subscribing to channels 1..n. Returns the
// socket (close it to end), or -1 with `why` set.
int stalled_client(uint16_t port, int channels, std::string& why) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  const int small = 4096;
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    why = "connect failed";
    ::close(fd);
    return -1;
  }
  const std::string req = "GET / HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                          "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                          "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                          "Sec-WebSocket-Version: 13\r\n"
                          "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";
  (void)::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
  std::string head;
  char c = 0;
  while (head.find("\r\n\r\n") == std::string::npos && ::recv(fd, &c, 1, 0) == 1) head += c;
  if (head.rfind("HTTP/1.1 101", 0) != 0) {
    why = "handshake refused: " + head;
    ::close(fd);
    return -1;
  }
  std::string sub = R"({"op":"subscribe","subscriptions":[)";
  for (int i = 1; i <= channels; ++i) {
    sub += (i > 1 ? "," : "") + fmt_sub(i);
  }
  sub += "]}";
  std::vector<uint8_t> frame{0x81};
  if (sub.size() < 126) {
    frame.push_back(static_cast<uint8_t>(0x80 | sub.size()));
  } else {
    frame.push_back(0x80 | 126);
    frame.push_back(static_cast<uint8_t>(sub.size() >> 8));
    frame.push_back(static_cast<uint8_t>(sub.size() & 0xff));
  }
  const uint8_t mask[4] = {0x12, 0x34, 0x56, 0x78};
  frame.insert(frame.end(), mask, mask + 4);
  for (std::size_t i = 0; i < sub.size(); ++i) {
    frame.push_back(static_cast<uint8_t>(sub[i]) ^ mask[i % 4]);
  }
  (void)::send(fd, frame.data(), frame.size(), MSG_NOSIGNAL);
  return fd;  // from here on nothing is read
}

TEST(SimUi, PageEngagesAHandAndItsDragMovesTheFollowerByTheScaledAmount) {
  // Chromium, node and the npm tools, and the page the build made: a missing one fails the
  // test naming it (support/test_tools.hpp).
  OPENMASTER_REQUIRE_TOOL(test_tools::need_chromium());
  OPENMASTER_REQUIRE_TOOL(live::live_test::prepare_live_js());
  std::string page;
  OPENMASTER_REQUIRE_TOOL(test_tools::need_built_page(page));

  const fs::path out = fresh_dir("page");
  Child sim(std::string(OPENMASTER_EXE) +
            " sim --scenario hands-on --duration 300 --seed 2 --ui 127.0.0.1:0 --web '" + page +
            "' --out '" + out.string() + "'");
  const std::string url = url_of(sim.read_until("live view on"));
  ASSERT_FALSE(url.empty()) << sim.text;
  const fs::path shot = fs::path(OPENMASTER_BINARY_DIR) / "sim_ui_test.png";
  const auto r = run_command("node '" + (live::live_test::kLiveJsDir / "sim_check.mjs").string() +
                             "' '" + url + "' '" + shot.string() + "'");
  ::kill(sim.pid, SIGINT);
  ASSERT_EQ(sim.wait(), 0) << sim.text;

  const auto brace = r.output.rfind("{\"errors\"");
  ASSERT_NE(brace, std::string::npos) << r.output;
  const json page_out = json::parse(r.output.substr(brace), nullptr, false);
  ASSERT_FALSE(page_out.is_discarded()) << r.output;
  ASSERT_EQ(r.exit_code, 0) << page_out.dump(1);
  for (const auto& e : page_out["errors"]) ADD_FAILURE() << "page error: " << e;
  EXPECT_TRUE(page_out["external"].empty()) << page_out["external"];

  // The scene draws: not blank, both console arms' colours, many meshes.
  const auto& scene = page_out["scene"];
  std::printf(
      "page: canvas %dx%d, luminance variance %.1f, right-arm px %d, left-arm px %d, "
      "%s meshes; screenshot %s\n",
      scene["width"].get<int>(), scene["height"].get<int>(), scene["variance"].get<double>(),
      scene["blue"].get<int>(), scene["orange"].get<int>(),
      page_out["first"]["meshes"].get<std::string>().c_str(), shot.c_str());
  EXPECT_GT(scene["variance"].get<double>(), 50.0);
  EXPECT_GT(scene["blue"].get<int>(), 300);
  EXPECT_GT(scene["orange"].get<int>(), 300);
  EXPECT_GE(std::stoi(page_out["first"]["meshes"].get<std::string>()), 30);
  // Joint angles shown by the page change between two frames (before and after the drag).
  const auto q1 = numbers(page_out["first"]["leaderQRight"]);
  const auto q2 = numbers(page_out["second"]["leaderQRight"]);
  ASSERT_EQ(q1.size(), 8u);
  ASSERT_EQ(q2.size(), 8u);
  double moved = 0.0;
  for (std::size_t j = 0; j < 8; ++j) moved = std::max(moved, std::abs(q2[j] - q1[j]));
  EXPECT_GT(moved, 5e-3);

  const json s = load(out / "summary.json");
  EXPECT_GE(s["live"]["commands"]["right"]["engage"].get<int>(), 1);
  EXPECT_GT(s["live"]["commands"]["right"]["hand"].get<int>(), 0);
  EXPECT_EQ(s["live"]["commands"]["left"]["engage"].get<int>(), 0);
  EXPECT_EQ(s["live"]["page_refused"].get<int>(), 0);
  EXPECT_EQ(s["recording"]["read_back"], s["recording"]["messages"]);
  // The page's own command rate against the per-client limit (live_access.hpp): it sends
  // hands-on at most every 20 ms while the drag lasts, plus its button clicks.
  const json& access = s["live"]["access"];
  std::printf("page: peak %d commands/s from one client (limit %g/s, burst %g); %d accepted\n",
              access["peak_client_commands_per_s"].get<int>(),
              access["rate_limit_hz"].get<double>(), access["rate_limit_burst"].get<double>(),
              access["accepted"].get<int>());
  EXPECT_LE(access["peak_client_commands_per_s"].get<double>(),
            access["rate_limit_hz"].get<double>() / 2);
  for (const char* reason : {"origin", "host", "token", "rate", "validation"}) {
    EXPECT_EQ(access["refused"][reason].get<int>(), 0) << reason;
  }
  EXPECT_EQ(s["live"]["url"].get<std::string>().find("token"), std::string::npos)
      << "the session token is in summary.json";

  const analysis::SessionData d = analysis::read_session(out / "session.mcap");
  ASSERT_EQ(d.hands.size(), 2u);
  const analysis::HandData& R = d.hands[0];
  const analysis::HandData& L = d.hands[1];
  // Engagement from the page is in the recording: the right hand starts released (pedal up,
  // nobody presses it in this scenario) and becomes engaged; the left hand never does.
  constexpr auto kEngaged = static_cast<uint8_t>(link::AdapterState::kEngaged);
  constexpr auto kReleased = static_cast<uint8_t>(link::AdapterState::kReleased);
  ASSERT_GT(R.follower.adapter_state.size(), 100u);
  EXPECT_EQ(R.follower.adapter_state.front(), kReleased);
  std::size_t first_engaged = 0;
  while (first_engaged < R.follower.adapter_state.size() &&
         R.follower.adapter_state[first_engaged] != kEngaged) {
    ++first_engaged;
  }
  ASSERT_LT(first_engaged, R.follower.adapter_state.size()) << "right never engaged";
  EXPECT_GT(R.follower.tip_F.t_ns[first_engaged] - R.follower.tip_F.t_ns.front(), 500'000'000)
      << "engaged before the page could have asked";
  for (uint8_t st : L.follower.adapter_state) ASSERT_NE(st, kEngaged);

  // The drag: the page's total displacement D (W) is the displacement of the simulated hand's
  // target; the handle follows it through the operator's grip; the follower tip moves by
  // s·A·Δp_master (Eq. 4). Measured from just before the hand target first moved to the end.
  const auto sent = page_out["sent"].get<std::vector<double>>();
  ASSERT_EQ(sent.size(), 3u);
  std::printf("page steps: %s; session time at the drag's end %.3f s, read at %.3f s\n",
              page_out["steps"].dump().c_str(), page_out["dragEndStreamS"].get<double>(),
              page_out["settledStreamS"].get<double>());
  const Eigen::Vector3d D(sent[0], sent[1], sent[2]);
  ASSERT_GT(D.norm(), 0.01) << "the drag sent less than 10 mm";
  const auto& truth = R.truth_hand_W;
  ASSERT_GT(truth.size(), 100u);
  std::size_t k0 = 0;
  while (k0 < truth.size() && (truth.p_m[k0] - truth.p_m.front()).norm() < 1e-5) ++k0;
  ASSERT_LT(k0, truth.size()) << "the hand target never moved";
  const int64_t t_before = truth.t_ns[k0] - 50'000'000;
  const int64_t t_end = truth.t_ns.back();
  const Eigen::Vector3d dH = truth.p_m.back() - truth.p_m[at_or_before(truth.t_ns, t_before)];
  const auto& m = R.master;
  const Eigen::Vector3d dM =
      m.p_W_m[at_or_before(m.t_ns, t_end)] - m.p_W_m[at_or_before(m.t_ns, t_before)];
  const auto& tip = R.follower.tip_F;
  const Eigen::Vector3d dS =
      tip.p_m[at_or_before(tip.t_ns, t_end)] - tip.p_m[at_or_before(tip.t_ns, t_before)];
  const auto a = s["adapter"]["right"]["alignment_F_W"].get<std::vector<double>>();
  ASSERT_EQ(a.size(), 9u);
  Eigen::Matrix3d A;
  A << a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8];
  const double scale = s["adapter"]["right"]["scale"].get<double>();
  const Eigen::Vector3d expect_from_drag = scale * A * D;
  const Eigen::Vector3d expect_from_master = scale * A * dM;
  std::printf(
      "drag D = (%.2f, %.2f, %.2f) mm; hand target moved (%.2f, %.2f, %.2f) mm; handle moved "
      "(%.2f, %.2f, %.2f) mm\nfollower tip moved (%.2f, %.2f, %.2f) mm; s·A·D = (%.2f, %.2f, "
      "%.2f) mm (error %.2f mm); s·A·Δp_master error %.2f mm\n",
      1e3 * D.x(), 1e3 * D.y(), 1e3 * D.z(), 1e3 * dH.x(), 1e3 * dH.y(), 1e3 * dH.z(), 1e3 * dM.x(),
      1e3 * dM.y(), 1e3 * dM.z(), 1e3 * dS.x(), 1e3 * dS.y(), 1e3 * dS.z(),
      1e3 * expect_from_drag.x(), 1e3 * expect_from_drag.y(), 1e3 * expect_from_drag.z(),
      1e3 * (dS - expect_from_drag).norm(), 1e3 * (dS - expect_from_master).norm());
  EXPECT_LT((dH - D).norm(), 1e-4);  // the simulated hand did exactly what the page sent
  // Tolerances: handle vs hand target 3 mm (grip spring 400 N/m against residual friction and
  // gravity error); follower tip vs s·A·Δp_master 0.5 mm (RCM tracking after settling), so vs
  // s·A·D: 0.5 mm + s·3 mm = 1.5 mm.
  EXPECT_LT((dM - D).norm(), 3e-3);
  EXPECT_LT((dS - expect_from_master).norm(), 0.5e-3);
  EXPECT_LT((dS - expect_from_drag).norm(), 1.5e-3);
  fs::remove_all(out);
}

// One paced 6 s bench session with the live view, optionally with a stalled client: its summary,
// and the machine's own wake-up lateness over the session (app_test::MachineStallWatch).
struct PacedRun {
  json summary;
  double machine_worst_ms = 0.0;  // the bare reference loops' worst lateness
  std::size_t machine_late = 0;   // their wake-ups later than 2 ms
};

// The session thread (both loops) runs at SCHED_FIFO kPacedRt, so the machine's other work
// (sanitized tests beside it, busy loops) does not preempt it and what is left of its lateness is
// the machine's own (measured beside it, one priority above) and the session's own work.
constexpr int kPacedRt = 10;

PacedRun paced_session(const fs::path& out, bool stalled) {
  fs::create_directories(out);
  // Paced at half real time: the sanitized build on a shared 2-core machine needs the headroom
  // to keep the wall clock at all; what is compared is the client's effect.
  { std::ofstream(out / "pace.yaml") << "console:\n  scheduler:\n    real_time_factor: 0.5\n"; }
  app_test::MachineStallWatch machine(kPacedRt + 1);
  Child sim(std::string(OPENMASTER_EXE) +
            " sim --scenario bench --duration 6 --seed 4 --ui 127.0.0.1:0 --ui-client-queue "
            "65536 --rt-priority " +
            std::to_string(kPacedRt) + " --config '" + (out / "pace.yaml").string() + "' --out '" +
            out.string() + "'");
  const std::string url = url_of(sim.read_until("live view on"));
  EXPECT_FALSE(url.empty()) << sim.text;
  if (url.empty()) return {};
  int fd = -1;
  if (stalled) {
    const auto port = static_cast<uint16_t>(std::stoi(url.substr(url.rfind(':') + 1)));
    std::string why;
    fd = stalled_client(port, 22, why);
    EXPECT_GE(fd, 0) << why;
  }
  const int code = sim.wait();
  machine.stop();
  if (fd >= 0) ::close(fd);
  EXPECT_EQ(code, 0) << sim.text;
  EXPECT_EQ(sim.text.find("SCHED_FIFO"), std::string::npos) << "refused: " << sim.text;
  PacedRun r;
  r.summary = load(out / "summary.json");
  for (const auto& l : machine.late()) {
    r.machine_worst_ms = std::max(r.machine_worst_ms, static_cast<double>(l.late_ns) * 1e-6);
  }
  r.machine_late = machine.late().size();
  return r;
}

// The practice scene on the page (`sim --scenario practice --ui`: the hands wait for a person):
// the instruments' jaws, the pieces and the sac drawn in the free view and in the endoscope view,
// from the practice channels decoded by the page with the advertised schemas (an independent CDR
// reader of our encoders); the FR3s stand where the instrument messages put their bases (their
// drawn flange on the shaft line, their drawn tip at the shaft end). Checks in practice_check.mjs.
TEST(SimUi, PracticePageDrawsTheInstrumentsTissueAndEndoscopeView) {
  OPENMASTER_REQUIRE_TOOL(test_tools::need_chromium());
  OPENMASTER_REQUIRE_TOOL(live::live_test::prepare_live_js());
  std::string page;
  OPENMASTER_REQUIRE_TOOL(test_tools::need_built_page(page));

  const fs::path out = fresh_dir("practice_page");
  Child sim(std::string(OPENMASTER_EXE) +
            " sim --scenario practice --duration 600 --seed 2 --ui 127.0.0.1:0 --web '" + page +
            "' --out '" + out.string() + "'");
  const std::string url = url_of(sim.read_until("live view on"));
  ASSERT_FALSE(url.empty()) << sim.text;
  const fs::path shot = fs::path(OPENMASTER_BINARY_DIR) / "sim_ui_practice.png";
  const auto r =
      run_command("node '" + (live::live_test::kLiveJsDir / "practice_check.mjs").string() + "' '" +
                  url + "' '" + shot.string() + "'");
  ::kill(sim.pid, SIGINT);
  ASSERT_EQ(sim.wait(), 0) << sim.text;

  const auto brace = r.output.rfind("{\"errors\"");
  ASSERT_NE(brace, std::string::npos) << r.output;
  const json o = json::parse(r.output.substr(brace), nullptr, false);
  ASSERT_FALSE(o.is_discarded()) << r.output;
  for (const auto& e : o["errors"]) ADD_FAILURE() << "page: " << e;
  ASSERT_EQ(r.exit_code, 0) << o.dump(1);
  const json& e = o["endoscope"];
  std::printf(
      "practice page: free view variance %.0f, tissue px %d; endoscope variance %.0f, jaw px %d, "
      "tissue px %d, piece px %d; %d pieces, %d elements, %d instruments drawn; %.0f s; "
      "screenshot %s\n",
      o["scene"]["variance"].get<double>(), o["scene"]["tissue"].get<int>(),
      e["variance"].get<double>(), e["jaw"].get<int>(), e["tissue"].get<int>(),
      e["piece"].get<int>(), std::stoi(o["dataset"]["practicePieces"].get<std::string>()),
      std::stoi(o["dataset"]["practiceElements"].get<std::string>()),
      std::stoi(o["dataset"]["practiceInstruments"].get<std::string>()), o["seconds"].get<double>(),
      shot.c_str());
  EXPECT_TRUE(o["ok"].get<bool>());
  EXPECT_EQ(o["dataset"]["practiceInstruments"], "2");
  EXPECT_EQ(o["dataset"]["practicePieces"], "3");
  EXPECT_EQ(o["dataset"]["practiceElements"], "54");
  // Piece 0 as the page decoded it rests on the board (S, mm): the page read our CDR right.
  const std::vector<double> p0 = numbers(o["dataset"]["piece0"]);
  ASSERT_EQ(p0.size(), 3u);
  EXPECT_NEAR(p0[0], 45.0, 2.0);
  EXPECT_NEAR(p0[1], -65.0, 2.0);
  EXPECT_NEAR(p0[2], 804.0, 2.0);
  const json s = load(out / "summary.json");
  EXPECT_EQ(s["scene"], "practice");
  EXPECT_FALSE(s.contains("practice_operator")) << "with --ui a person does the tasks";
}

TEST(SimUi, AClientThatNeverReadsCostsNoDeadlineAndNoRecordedMessage) {
  const fs::path out = fresh_dir("stall");
  const PacedRun base = paced_session(out / "base", false);
  const PacedRun run = paced_session(out / "stalled", true);
  const json& s = run.summary;
  ASSERT_TRUE(base.summary.contains("live") && s.contains("live"));
  auto loop = [](const json& j, const char* name, const char* k) {
    return j["loops"][name][k].get<double>();
  };
  for (const PacedRun* p : {&base, &run}) {
    std::printf(
        "%s: 200 Hz loop %g missed (%g overruns, max late %.2f ms), 1 kHz loop %g missed (%g "
        "overruns, max late %.2f ms); machine: %zu reference wake-ups later than 2 ms, worst "
        "%.2f ms; real-time factor %.3f (paced at 0.5)\n",
        p == &base ? "no client     " : "stalled client",
        loop(p->summary, "console_200hz", "missed_deadlines"),
        loop(p->summary, "console_200hz", "overruns"),
        loop(p->summary, "console_200hz", "max_late_ms"),
        loop(p->summary, "follower_1khz", "missed_deadlines"),
        loop(p->summary, "follower_1khz", "overruns"),
        loop(p->summary, "follower_1khz", "max_late_ms"), p->machine_late, p->machine_worst_ms,
        p->summary["realtime_factor"].get<double>());
  }
  std::printf("stalled client: %s\n", s["live"]["clients_at_end"].dump().c_str());
  // A producer that waited for the client would never finish: the client never reads, so a
  // blocking send would stall the session for good (and the test would time out). That the
  // paced session ends, the client was dropped frames, the producer rings dropped nothing and the
  // recording is complete shows the session did not wait for the client.
  EXPECT_EQ(s["recording"]["dropped"].get<int64_t>(), 0);
  EXPECT_EQ(s["recording"]["read_back"], s["recording"]["messages"]);
  EXPECT_EQ(s["live"]["dropped_producer"].get<int64_t>(), 0);
  ASSERT_EQ(s["live"]["clients_at_end"].size(), 1u);
  const auto& c = s["live"]["clients_at_end"][0];
  EXPECT_EQ(c["subscriptions"].get<int>(), 22);
  EXPECT_GT(c["frames_dropped"].get<int64_t>(), 0) << "the client was never stalled";
  // No deadline: the loops' own lateness behind the paced schedule (summary loops.*.max_late_ms,
  // the slot monitor's wall-clock measure) is no worse with the client than what the machine
  // itself cost — the larger of the run without a client and the bare reference loops' worst
  // wake-up beside this run — plus two 200 Hz periods (10 ms). The margin: a session loop sees a
  // stall of the machine up to 6.2 ms longer than the reference loops do (measured: 17.5 ms
  // against 11.3 ms, no client, load about 1), and the session's own tick work under the
  // sanitizers is below 1 ms. A wait for the client of even a few ms per stalled send would pile
  // up beyond that within the 6 s. Measured (sanitized, 2 cores): 1 kHz loop 0.8–2.9 ms with the
  // client against 0.9–17.6 ms without and 2.2–11.3 ms for the reference; beside two busy loops
  // 1.2–1.5 ms against 1.9–10.5 ms and 5.0–13.9 ms.
  for (const char* name : {"console_200hz", "follower_1khz"}) {
    const double bound =
        std::max(loop(base.summary, name, "max_late_ms"), run.machine_worst_ms) + 10.0;
    EXPECT_LE(loop(s, name, "max_late_ms"), bound) << name;
  }
  fs::remove_all(out);
}

// Issue 18, as reported: a web page of another origin opens a WebSocket to a running
// `sim --ui` and publishes {"cmd":"estop","side":"both"}; a same-origin client that does not
// hold the session token publishes engage and estop. Neither changes the session.
TEST(SimUi, ForeignOriginAndTokenlessClientsCannotCommandTheSession) {
  OPENMASTER_REQUIRE_TOOL(live::live_test::prepare_live_js());
  const fs::path out = fresh_dir("access");
  Child sim(std::string(OPENMASTER_EXE) +
            " sim --scenario bench --duration 10 --seed 3 --ui 127.0.0.1:0 --out '" + out.string() +
            "'");
  const std::string url = url_of(sim.read_until("live view on"));
  ASSERT_NE(url.find("/?token="), std::string::npos) << sim.text;
  const std::string hostport = url.substr(7, url.find('/', 7) - 7);
  const std::string token_query = url.substr(url.find('?'));
  auto client = [&](const std::string& ws, const json& commands, const std::string& env) {
    return run_command(
        env + " node '" + (live::live_test::kLiveJsDir / "foxglove_client.mjs").string() + "' '" +
        ws + "' foxglove.sdk.v1 5 20000 '" + commands.dump() + "' /openmaster/right/master_state");
  };
  const json estop =
      json::array({{{"topic", "/openmaster/control"}, {"cmd", "estop"}, {"side", "both"}}});
  const json engage_estop =
      json::array({{{"topic", "/openmaster/control"}, {"cmd", "engage"}, {"side", "right"}},
                   {{"topic", "/openmaster/control"}, {"cmd", "estop"}, {"side", "both"}}});
  // Cross-site: even with the token (it would not have it), refused at the upgrade.
  const auto cross = client("ws://" + hostport + "/" + token_query, estop,
                            "OM_ORIGIN=http://attacker.example OM_FORCE_PUBLISH=1");
  EXPECT_NE(cross.exit_code, 0) << cross.output;
  EXPECT_NE(cross.output.find("403"), std::string::npos) << cross.output;
  // Same origin, no token: views, its commands refused.
  const auto tokenless = client("ws://" + hostport + "/", engage_estop,
                                "OM_ORIGIN=http://" + hostport + " OM_FORCE_PUBLISH=1");
  EXPECT_EQ(tokenless.exit_code, 0) << tokenless.output;
  EXPECT_NE(tokenless.output.find("no valid session token"), std::string::npos) << tokenless.output;
  EXPECT_EQ(tokenless.output.find("clientPublish"), std::string::npos) << tokenless.output;
  ASSERT_EQ(sim.wait(), 0) << sim.text;

  const json s = load(out / "summary.json");
  for (const char* side : {"right", "left"}) {
    EXPECT_EQ(s["live"]["commands"][side]["estop"].get<int>(), 0) << side;
    EXPECT_EQ(s["live"]["commands"][side]["engage"].get<int>(), 0) << side;
  }
  const json& access = s["live"]["access"];
  EXPECT_EQ(access["accepted"].get<int>(), 0) << access.dump();
  EXPECT_EQ(access["refused"]["origin"].get<int>(), 1) << access.dump();
  EXPECT_EQ(access["refused"]["token"].get<int>(), 2) << access.dump();
  EXPECT_EQ(s["live"]["page_refused"].get<int>(), 2);
  EXPECT_EQ(s["recording"]["read_back"], s["recording"]["messages"]);
  // The records, with the client's id, in the session recording; never the token.
  record::McapReader reader;
  ASSERT_TRUE(reader.open(out / "session.mcap").ok());
  uint16_t channel = 0;
  for (const auto& [id, c] : reader.channels()) {
    if (c.topic == "/openmaster/live/commands") channel = id;
  }
  ASSERT_NE(channel, 0) << "no /openmaster/live/commands channel";
  std::vector<json> recs;
  std::string raw;
  (void)reader.read_messages([&](const record::McapMessageView& m) {
    if (m.channel_id != channel) return;
    const std::string text(reinterpret_cast<const char*>(m.data.data()), m.data.size());
    raw += text + "\n";
    recs.push_back(json::parse(text, nullptr, false));
  });
  ASSERT_EQ(recs.size(), 3u) << raw;
  EXPECT_EQ(recs[0]["reason"], "origin");
  EXPECT_EQ(recs[0]["event"], "upgrade");
  for (std::size_t i = 1; i < 3; ++i) {
    EXPECT_EQ(recs[i]["reason"], "token") << raw;
    EXPECT_EQ(recs[i]["accepted"], false) << raw;
    EXPECT_GT(recs[i]["client"].get<int>(), 0) << raw;
  }
  EXPECT_EQ(recs[1]["cmd"], "engage");
  EXPECT_EQ(recs[2]["cmd"], "estop");
  EXPECT_EQ(raw.find(token_query.substr(7)), std::string::npos) << "the token was recorded";
  fs::remove_all(out);
}

}  // namespace
}  // namespace openmaster

#pragma once
// The outside tools the browser, Node and live-page tests need: Chromium, node (and npm), the npm
// packages of a tools folder, and the live page the build made. A test that needs one asserts it
// with OPENMASTER_REQUIRE_TOOL: a missing tool is a failure that names what is missing and how to
// get it, never a skip — a suite that passes on a machine that could not run it proves nothing
// (issue 19). scripts/install-deps installs every one of them (`make test` runs it first).
//
// What each check looks at, and the environment it honours (tests/harness/missing_tools.sh runs
// the affected tests with each tool taken away this way and checks that they fail naming it):
//   Chromium      $CHROMIUM, else /usr/bin/chromium (the .mjs scripts launch the same path)
//   node, npm     found on $PATH
//   npm packages  <folder>/node_modules/<package>/package.json; a missing one is installed with
//                 `npm ci` (the npm cache first) under a lock, and the failure of that is the
//                 failure of the test. $OPENMASTER_TEST_JS_ROOT, when set, is the directory the
//                 tools folders (tests/live/live_js, tests/analysis/js) are taken from instead of
//                 the source tree
//   the page      $OPENMASTER_TEST_PAGE_DIR, else <build>/web (cmake/OpenMasterWeb.cmake builds
//                 it with the `openmaster` target); the tests never build a page of their own

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <string>

namespace openmaster::test_tools {

// A shell command's exit code and its stdout+stderr.
struct ShellResult {
  int exit_code = -1;
  std::string output;
};

inline ShellResult shell(const std::string& command) {
  ShellResult r;
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), p) != nullptr) r.output += buf.data();
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::string(v) : fallback;
}

// A tools folder of the source tree (e.g. "tests/live/live_js"), or of $OPENMASTER_TEST_JS_ROOT.
inline std::filesystem::path js_dir(const std::string& relative) {
  return std::filesystem::path(env_or("OPENMASTER_TEST_JS_ROOT", OPENMASTER_SOURCE_DIR)) / relative;
}

inline std::string chromium_path() { return env_or("CHROMIUM", "/usr/bin/chromium"); }

// Each check returns "" when the tool is there, else the failure message.
inline std::string need_chromium() {
  const std::string path = chromium_path();
  if (::access(path.c_str(), X_OK) == 0 && std::filesystem::is_regular_file(path)) return "";
  return "missing test tool: Chromium (" + path +
         " is not an executable file; scripts/install-deps installs the Debian package "
         "chromium, $CHROMIUM names another browser binary)";
}

inline std::string need_program(const std::string& program, const std::string& package) {
  if (shell("command -v '" + program + "'").exit_code == 0) return "";
  return "missing test tool: " + program + " (not found on PATH=" + env_or("PATH", "") +
         "; scripts/install-deps installs the Debian package " + package + ")";
}

inline std::string need_node() { return need_program("node", "nodejs"); }

// The npm packages of the tools folder `dir` (its package-lock.json), installed once if missing.
inline std::string need_npm_packages(const std::filesystem::path& dir,
                                     std::initializer_list<const char*> packages) {
  auto missing = [&] {
    std::string m;
    for (const char* p : packages) {
      if (!std::filesystem::exists(dir / "node_modules" / p / "package.json")) {
        m += (m.empty() ? "" : ", ") + std::string(p);
      }
    }
    return m;
  };
  if (missing().empty()) return "";
  if (std::string why = need_node(); !why.empty()) return why;
  if (std::string why = need_program("npm", "npm"); !why.empty()) return why;
  // One installer at a time per folder (parallel ctest runs share it); the cache first.
  std::string lock = "/tmp/openmaster-npm-" + dir.filename().string() + "-" +
                     std::to_string(std::hash<std::string>{}(dir.string())) + ".lock";
  const ShellResult r = shell("cd '" + dir.string() + "' && flock '" + lock +
                              "' sh -c 'npm ci --offline --no-audit --no-fund || "
                              "npm ci --no-audit --no-fund'");
  const std::string still = missing();
  if (still.empty()) return "";
  return "missing test tool: the npm packages " + still + " in " + (dir / "node_modules").string() +
         " (scripts/install-deps installs them; `npm ci` here exited " +
         std::to_string(r.exit_code) + "):\n" + r.output;
}

// The live page the build made (its directory in `page`).
inline std::string need_built_page(std::string& page) {
  const std::filesystem::path dir = env_or(
      "OPENMASTER_TEST_PAGE_DIR", (std::filesystem::path(OPENMASTER_BINARY_DIR) / "web").string());
  page = dir.string();
  if (std::filesystem::is_regular_file(dir / "index.html")) return "";
  return "missing test tool: the built live page (" + (dir / "index.html").string() +
         " does not exist; the build makes it with the openmaster target when node and "
         "web/node_modules were there at configure time — run scripts/install-deps, then cmake "
         "and `ninja openmaster_web`)";
}

}  // namespace openmaster::test_tools

// Fails (and ends) the current test with the message when a tool is missing.
#define OPENMASTER_REQUIRE_TOOL(check)                                 \
  do {                                                                 \
    const std::string openmaster_tool_why_ = (check);                  \
    ASSERT_TRUE(openmaster_tool_why_.empty()) << openmaster_tool_why_; \
  } while (false)

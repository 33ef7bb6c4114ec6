#pragma once
// Who may use the live view, and who may command through it (issue 18). Pure functions and small
// value types, used by LiveServer on its thread and tested on their own.
//
// Three gates, in order:
//   1. Host (every HTTP request and the WebSocket upgrade): the Host header must name this server
//      — its bound address, localhost / 127.0.0.1 / [::1], or a configured name — with the bound
//      port. A DNS-rebinding page reaches the server under the attacker's name and is refused
//      (403). On a wildcard bind (0.0.0.0, ::) any IP literal is accepted as well: an IP literal
//      cannot be rebound.
//   2. Origin (the WebSocket upgrade): a browser always sends Origin; it must be the page's own
//      origin (http(s)://<an accepted host>:<port>, https when the server runs TLS) or one listed
//      in configuration (e.g. https://app.foxglove.dev, Foxglove's web app). Anything else —
//      another site's page opening a WebSocket to the console (cross-site WebSocket hijacking) —
//      is refused with 403 before any protocol message. No Origin at all is a native client (a
//      Foxglove desktop app, a script): it cannot be driven by a web page, so it may connect,
//      but like any client it needs the token to command.
//   3. Token (commands): each session makes a random 128-bit token, printed with the page URL
//      (`http://127.0.0.1:8765/?token=<32 hex>`); a client presents it as the `token` query
//      parameter of its WebSocket URL (`ws://127.0.0.1:8765/?token=<hex>`). Only such a client
//      is offered `clientPublish`; any other may subscribe and view, and its publications are
//      refused with a status message. The comparison is constant-time; the token is never
//      recorded nor logged (the printed URL is the only copy the session gives out).
// Then per client: a token bucket of commands (LiveRateLimit).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace openmaster::live {

inline constexpr std::size_t kTokenBytes = 16;  // 128 bits
using LiveToken = std::array<uint8_t, kTokenBytes>;

// A fresh token from the kernel's CSPRNG (getrandom(2), else /dev/urandom). Throws
// std::runtime_error when neither works.
LiveToken make_live_token();
// 32 lowercase hex digits.
std::string token_hex(const LiveToken& token);
// Exactly 32 hex digits (either case; surrounding whitespace ignored), else nullopt.
std::optional<LiveToken> parse_token_hex(std::string_view text);
// The token held in `path` (its whole content: 32 hex digits, a trailing newline allowed).
// Throws std::invalid_argument naming the file (never echoing its content) when it cannot be read
// or does not hold a token.
LiveToken read_token_file(const std::string& path);
// Constant-time comparison (time independent of where the two differ).
bool tokens_equal(const LiveToken& a, const LiveToken& b) noexcept;
// The value of query parameter `name` in an HTTP request target ("/?token=ab&x=1"), if present.
std::optional<std::string_view> query_parameter(std::string_view target, std::string_view name);

// What the Host and Origin of a request are checked against.
struct LiveHostPolicy {
  std::string bound_address;         // as configured ("127.0.0.1", "::1", "0.0.0.0", "localhost")
  uint16_t port = 0;                 // the bound port
  bool tls = false;                  // the page is served over https (origin scheme https)
  std::vector<std::string> names;    // further accepted host names (--ui-host), lowercase or not
  std::vector<std::string> origins;  // further accepted origins, e.g. "https://app.foxglove.dev"
};

// Gate 1: whether a Host header value ("127.0.0.1:8765", "[::1]:8765", "localhost:8765") names
// this server.
bool host_allowed(std::string_view host, const LiveHostPolicy& policy);
// Gate 2: whether a present Origin header value is the page's own origin or a configured one.
// ("null", an opaque origin, is never accepted.)
bool origin_allowed(std::string_view origin, const LiveHostPolicy& policy);

// Why a connection or a command was refused (or kNone: accepted). Names (summary.json, the
// command record): origin, host, token, read_only, rate, validation, not_applied, not_polled.
enum class LiveRefusal : uint8_t {
  kNone,        // accepted
  kOrigin,      // upgrade refused: Origin not accepted (a refused connection, no command)
  kHost,        // upgrade or page request refused: Host not accepted (DNS rebinding)
  kToken,       // publication from a client without a valid token
  kReadOnly,    // publication to a view-only session (replay, --ui-readonly)
  kRate,        // above the client's command rate limit
  kValidation,  // malformed or out-of-range command (parse_live_command)
  kNotApplied,  // a command this side does not apply (LiveUi::accept_only)
  kNotPolled,   // valid, but the control side's ring was full
};
inline constexpr std::size_t kLiveRefusalCount = 9;
const char* live_refusal_name(LiveRefusal r);

// Per-client command rate limit: a token bucket of `burst` commands refilled at `rate_hz`.
// The page sends hands-on messages at most every 20 ms (50 Hz, frame-locked: 30 Hz at 60 fps)
// plus a few button clicks; the default limit, 100 commands/s with a burst of 100, is twice the
// page's ceiling.
struct LiveRateLimit {
  double rate_hz = 100.0;  // sustained commands per second per client (0: no limit)
  double burst = 100.0;    // commands that may come at once

  template <class V>
  void visit(V& v) {
    v("rate_hz", rate_hz);
    v("burst", burst);
  }
};

class LiveTokenBucket {
 public:
  explicit LiveTokenBucket(LiveRateLimit limit = {}) : limit_(limit), tokens_(limit.burst) {}
  // One command at `now_ns` (steady clock): false when over the limit.
  bool take(int64_t now_ns) noexcept;

 private:
  LiveRateLimit limit_;
  double tokens_;
  int64_t last_ns_ = -1;
};

}  // namespace openmaster::live

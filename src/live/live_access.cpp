#include "live/live_access.hpp"

#include <sys/random.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace openmaster::live {

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front())) != 0) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back())) != 0) s.remove_suffix(1);
  return s;
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// "host:port", "[v6]:port", "host" → lowercase host (brackets removed) and port (0 if absent).
bool split_host_port(std::string_view text, std::string& host, uint16_t& port, bool& has_port) {
  has_port = false;
  port = 0;
  std::string_view h = text;
  std::string_view p;
  if (!text.empty() && text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string_view::npos) return false;
    h = text.substr(1, close - 1);
    const auto rest = text.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') return false;
      p = rest.substr(1);
      has_port = true;
    }
  } else {
    const auto colon = text.find(':');
    if (colon != std::string_view::npos) {
      if (text.find(':', colon + 1) != std::string_view::npos) return false;  // bare IPv6
      h = text.substr(0, colon);
      p = text.substr(colon + 1);
      has_port = true;
    }
  }
  if (h.empty()) return false;
  if (has_port) {
    unsigned v = 0;
    const auto r = std::from_chars(p.data(), p.data() + p.size(), v);
    if (p.empty() || r.ec != std::errc() || r.ptr != p.data() + p.size() || v > 65535) {
      return false;
    }
    port = static_cast<uint16_t>(v);
  }
  host = lower(h);
  return true;
}

bool is_ipv4_literal(std::string_view s) {
  int parts = 0;
  while (true) {
    unsigned v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr == s.data() || v > 255) return false;
    ++parts;
    s.remove_prefix(static_cast<std::size_t>(r.ptr - s.data()));
    if (s.empty()) break;
    if (s.front() != '.') return false;
    s.remove_prefix(1);
  }
  return parts == 4;
}

bool is_ipv6_literal(std::string_view s) {
  return s.find(':') != std::string_view::npos &&
         s.find_first_not_of("0123456789abcdef:.") == std::string_view::npos;
}

bool host_name_allowed(const std::string& host, const LiveHostPolicy& policy) {
  std::string bound(policy.bound_address);
  if (!bound.empty() && bound.front() == '[' && bound.back() == ']') {
    bound = bound.substr(1, bound.size() - 2);
  }
  bound = lower(bound);
  if (host == "localhost" || host == "127.0.0.1" || host == "::1" || host == bound) return true;
  for (const std::string& n : policy.names) {
    if (host == lower(n)) return true;
  }
  // A wildcard bind answers on every address of the machine; an IP literal cannot be rebound.
  const bool wildcard = bound == "0.0.0.0" || bound == "::";
  return wildcard && (is_ipv4_literal(host) || is_ipv6_literal(host));
}

}  // namespace

LiveToken make_live_token() {
  LiveToken t{};
  std::size_t got = 0;
  while (got < t.size()) {
    const ssize_t n = ::getrandom(t.data() + got, t.size() - got, 0);
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  if (got == t.size()) return t;
  std::ifstream in("/dev/urandom", std::ios::binary);
  in.read(reinterpret_cast<char*>(t.data()), static_cast<std::streamsize>(t.size()));
  if (!in) {
    throw std::runtime_error(
        "live view: cannot make a session token: getrandom() and /dev/urandom both failed");
  }
  return t;
}

std::string token_hex(const LiveToken& token) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s;
  s.reserve(2 * token.size());
  for (const uint8_t b : token) {
    s.push_back(kDigits[b >> 4]);
    s.push_back(kDigits[b & 0x0f]);
  }
  return s;
}

std::optional<LiveToken> parse_token_hex(std::string_view text) {
  text = trim(text);
  if (text.size() != 2 * kTokenBytes) return std::nullopt;
  LiveToken t{};
  for (std::size_t i = 0; i < kTokenBytes; ++i) {
    const int hi = hex_value(text[2 * i]);
    const int lo = hex_value(text[2 * i + 1]);
    if (hi < 0 || lo < 0) return std::nullopt;
    t[i] = static_cast<uint8_t>((hi << 4) | lo);
  }
  return t;
}

LiveToken read_token_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::invalid_argument("--ui-token-file " + path + ": cannot be read");
  }
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto t = parse_token_hex(content);
  if (!t) {
    throw std::invalid_argument("--ui-token-file " + path +
                                ": expected 32 hex digits (a 128-bit token, e.g. from `openssl "
                                "rand -hex 16`), got " +
                                std::to_string(trim(content).size()) + " other character(s)");
  }
  return *t;
}

bool tokens_equal(const LiveToken& a, const LiveToken& b) noexcept {
  volatile uint8_t diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff = static_cast<uint8_t>(diff | (a[i] ^ b[i]));
  return diff == 0;
}

std::optional<std::string_view> query_parameter(std::string_view target, std::string_view name) {
  const auto q = target.find('?');
  if (q == std::string_view::npos) return std::nullopt;
  std::string_view rest = target.substr(q + 1);
  if (const auto hash = rest.find('#'); hash != std::string_view::npos) rest = rest.substr(0, hash);
  while (!rest.empty()) {
    const auto amp = rest.find('&');
    const std::string_view pair = rest.substr(0, amp);
    const auto eq = pair.find('=');
    if (pair.substr(0, eq) == name) {
      return eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1);
    }
    if (amp == std::string_view::npos) break;
    rest.remove_prefix(amp + 1);
  }
  return std::nullopt;
}

bool host_allowed(std::string_view host_header, const LiveHostPolicy& policy) {
  std::string host;
  uint16_t port = 0;
  bool has_port = false;
  if (!split_host_port(trim(host_header), host, port, has_port)) return false;
  if (!has_port) port = policy.tls ? 443 : 80;
  return port == policy.port && host_name_allowed(host, policy);
}

bool origin_allowed(std::string_view origin, const LiveHostPolicy& policy) {
  std::string o = lower(trim(origin));
  while (!o.empty() && o.back() == '/') o.pop_back();
  if (o.empty() || o == "null") return false;
  for (const std::string& allowed : policy.origins) {
    std::string a = lower(trim(allowed));
    while (!a.empty() && a.back() == '/') a.pop_back();
    if (!a.empty() && o == a) return true;
  }
  const std::string_view scheme = policy.tls ? "https://" : "http://";
  if (o.rfind(scheme, 0) != 0) return false;
  const std::string_view hostport = std::string_view(o).substr(scheme.size());
  if (hostport.find('/') != std::string_view::npos) return false;
  return host_allowed(hostport, policy);
}

const char* live_refusal_name(LiveRefusal r) {
  switch (r) {
    case LiveRefusal::kNone:
      return "accepted";
    case LiveRefusal::kOrigin:
      return "origin";
    case LiveRefusal::kHost:
      return "host";
    case LiveRefusal::kToken:
      return "token";
    case LiveRefusal::kReadOnly:
      return "read_only";
    case LiveRefusal::kRate:
      return "rate";
    case LiveRefusal::kValidation:
      return "validation";
    case LiveRefusal::kNotApplied:
      return "not_applied";
    case LiveRefusal::kNotPolled:
      return "not_polled";
  }
  return "?";
}

bool LiveTokenBucket::take(int64_t now_ns) noexcept {
  if (limit_.rate_hz <= 0.0) return true;
  if (last_ns_ >= 0 && now_ns > last_ns_) {
    tokens_ = std::min(limit_.burst,
                       tokens_ + static_cast<double>(now_ns - last_ns_) * 1e-9 * limit_.rate_hz);
  }
  last_ns_ = std::max(last_ns_, now_ns);
  if (tokens_ < 1.0) return false;
  tokens_ -= 1.0;
  return true;
}

}  // namespace openmaster::live

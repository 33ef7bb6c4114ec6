#pragma once
// Reads an OpenMaster session recording (record/session_layout.hpp) into SessionData.
// Non-MCAP input throws SessionReadError naming the file; a truncated or partly corrupt file is
// read as far as it goes and the notes say what was missing; absent channels leave their series
// empty (the analysis then skips those sections and says so).

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "analysis/series.hpp"

namespace openmaster::analysis {

class SessionReadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SessionFileInfo {
  uint64_t messages = 0;
  uint64_t channels = 0;
  bool truncated = false;
  std::string scenario;
  std::string seed;
};

SessionData read_session(const std::filesystem::path& path, SessionFileInfo* info = nullptr);

// The recording read once for `analyze`, one hand at a time in memory: the series of the first
// hand stay in memory, those of the later hands go to an anonymous temporary file in blocks as
// they are read, and take_hand() gives each hand's series (reading them back). Only what the
// analysis and the report read is kept (no operator-truth positions, received publication
// stamps or hold reasons). Notes, the true lag and the sides are those read_session() gives.
class SessionStream {
 public:
  explicit SessionStream(const std::filesystem::path& path, SessionFileInfo* info = nullptr);
  ~SessionStream();
  SessionStream(const SessionStream&) = delete;
  SessionStream& operator=(const SessionStream&) = delete;

  // The session: notes, lag, the hands' sides (their series are for take_hand()).
  [[nodiscard]] const SessionData& session() const noexcept;
  // Hand h with its series, once per hand.
  HandData take_hand(std::size_t h);
  // The same into `hand`, whose series' buffers (an earlier hand's) hold the ones read back: a
  // later hand's series land in memory already faulted in instead of fresh pages.
  void take_hand(std::size_t h, HandData& hand);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace openmaster::analysis

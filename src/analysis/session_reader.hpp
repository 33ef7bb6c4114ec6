#pragma once
// Reads an OpenMaster session recording (record/session_layout.hpp) into SessionData.
// Non-MCAP input throws SessionReadError naming the file; a truncated or partly corrupt file is
// read as far as it goes and the notes say what was missing; absent channels leave their series
// empty (the analysis then skips those sections and says so).

#include <filesystem>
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

}  // namespace openmaster::analysis

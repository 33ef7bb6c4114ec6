#pragma once
// Fuzz harness: MCAP reader (record/mcap_reader.hpp). Takes arbitrary bytes, drives one decoder and
// checks its invariants (a violation aborts). Used by the libFuzzer target of the same name
// (fuzz/run.sh) and by the corpus replay test in the normal build, which runs every file of
// fuzz/corpus/<target>/.

#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "record/mcap_reader.hpp"

namespace openmaster::fuzz {

#ifndef OPENMASTER_FUZZ_CHECK_DATA
#define OPENMASTER_FUZZ_CHECK_DATA
inline void check_data(bool ok) {
  if (!ok) std::abort();
}
#endif

// MCAP reader: never crashes on any file; fatal errors leave nothing to read; otherwise every
// message reported was delivered, offsets stay inside the file.
inline int run_mcap(const uint8_t* data, std::size_t n) {
  // The input lives in an anonymous in-memory file (memfd), opened by path through /proc: the
  // reader gets a real file and nothing is left on disk, however the run ends.
  static const int fd = ::memfd_create("openmaster_fuzz_mcap", MFD_CLOEXEC);
  check_data(fd >= 0);
  static const std::string path = "/proc/self/fd/" + std::to_string(fd);
  check_data(::ftruncate(fd, 0) == 0);
  for (std::size_t done = 0; done < n;) {
    const ssize_t w = ::pwrite(fd, data + done, n - done, static_cast<off_t>(done));
    check_data(w > 0);
    done += static_cast<std::size_t>(w);
  }
  record::McapReader reader;
  const record::McapStatus st = reader.open(path);
  if (!st.ok()) {
    check_data(st.error != record::McapError::kOk);
    return 0;
  }
  check_data(reader.file_size() == n);
  uint64_t seen = 0;
  const record::McapScanReport rep = reader.read_messages([&](const record::McapMessageView& m) {
    ++seen;
    check_data(m.data.size() <= n);
    check_data(m.chunk_offset < n || m.chunk_offset == 0);
  });
  check_data(rep.messages == seen);
  check_data(rep.valid_end <= n);
  return 0;
}

}  // namespace openmaster::fuzz

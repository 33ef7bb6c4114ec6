#pragma once
// Fuzz harness: MCAP reader (record/mcap_reader.hpp). Takes arbitrary bytes, drives one decoder and
// checks its invariants (a violation aborts). Used by the libFuzzer target of the same name
// (fuzz/run.sh) and by the corpus replay test in the normal build, which runs every file of
// fuzz/corpus/<target>/.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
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
  static const std::string path =
      "/tmp/openmaster_fuzz_mcap_" + std::to_string(static_cast<long>(::getpid())) + ".mcap";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    check_data(f != nullptr);
    if (n > 0) check_data(std::fwrite(data, 1, n, f) == n);
    std::fclose(f);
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

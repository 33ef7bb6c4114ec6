#pragma once
// Fuzz harness: Parquet reader (dataset/parquet.hpp). Takes arbitrary bytes as a file, reads its
// footer and decodes every column chunk of every row group; checks its invariants (a violation
// aborts). Used by the libFuzzer target of the same name (fuzz/run.sh) and by the corpus replay
// test in the normal build, which runs every file of fuzz/corpus/parquet/.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "dataset/parquet.hpp"

namespace openmaster::fuzz {

#ifndef OPENMASTER_FUZZ_CHECK_DATA
#define OPENMASTER_FUZZ_CHECK_DATA
inline void check_data(bool ok) {
  if (!ok) std::abort();
}
#endif

// Never crashes; a refused file or chunk is a parquet::Error with a message; a decoded chunk has
// the row group's rows, list offsets that start at 0, never decrease and end at the value count,
// and null masks of the right length.
inline int run_parquet(const uint8_t* data, std::size_t n) {
  namespace pq = openmaster::dataset::parquet;
  try {
    const pq::Reader r = pq::Reader::from_bytes(std::vector<uint8_t>(data, data + n), "fuzz");
    for (int g = 0; g < r.num_row_groups(); ++g) {
      for (std::size_t c = 0; c < r.columns().size(); ++c) {
        try {
          const pq::Column col = r.read_column(g, static_cast<int>(c));
          check_data(static_cast<int64_t>(col.rows()) == r.row_group(g).num_rows);
          if (col.list) {
            check_data(!col.offsets.empty() && col.offsets.front() == 0);
            check_data(col.offsets.back() == static_cast<int64_t>(col.values()));
            for (std::size_t i = 1; i < col.offsets.size(); ++i) {
              check_data(col.offsets[i] >= col.offsets[i - 1]);
            }
          }
          check_data(col.row_valid.empty() || col.row_valid.size() == col.rows());
          check_data(col.element_valid.empty() || col.element_valid.size() == col.values());
        } catch (const pq::Error& e) {
          check_data(e.what()[0] != '\0');
        }
      }
    }
  } catch (const pq::Error& e) {
    check_data(e.what()[0] != '\0');
  }
  return 0;
}

}  // namespace openmaster::fuzz

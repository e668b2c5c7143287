#pragma once
// Streaming CSV writer with a header row (per-tick logs, per-image metrics, training curves).
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace lapfov::app {

class CsvWriter {
 public:
  /// Opens `path` and writes the header. Throws std::runtime_error naming the path on failure.
  CsvWriter(const std::string& path, const std::vector<std::string>& columns);
  /// Writes one row; `values.size()` must equal the number of columns.
  void row(const std::vector<double>& values);
  /// Writes one row of preformatted cells.
  void row_text(const std::vector<std::string>& cells);
  /// Hands the rows written so far to the operating system (a killed process keeps them).
  /// Throws std::runtime_error naming the path when writing has failed (e.g. disk full).
  void flush() {
    out_.flush();
    if (!out_) throw std::runtime_error("cannot write '" + path_ + "'");
  }
  size_t columns() const { return n_; }

 private:
  std::ofstream out_;
  std::string path_;
  size_t n_;
};

}  // namespace lapfov::app

#pragma once
// Streaming CSV writer with a header row (per-tick logs, per-image metrics, training curves).
#include <fstream>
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
  void flush() { out_.flush(); }
  size_t columns() const { return n_; }

 private:
  std::ofstream out_;
  std::string path_;
  size_t n_;
};

}  // namespace lapfov::app

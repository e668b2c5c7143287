#include "lapfov/app/csv.hpp"

#include <iomanip>
#include <limits>
#include <stdexcept>

namespace lapfov::app {

CsvWriter::CsvWriter(const std::string& path, const std::vector<std::string>& columns)
    : out_(path), path_(path), n_(columns.size()) {
  if (!out_) throw std::runtime_error("cannot open '" + path + "' for writing");
  for (size_t i = 0; i < columns.size(); ++i) out_ << (i ? "," : "") << columns[i];
  out_ << '\n';
  out_ << std::setprecision(std::numeric_limits<double>::max_digits10 - 2);
}

void CsvWriter::row(const std::vector<double>& values) {
  if (values.size() != n_)
    throw std::logic_error("CSV '" + path_ + "': row has " + std::to_string(values.size()) +
                           " values, header has " + std::to_string(n_));
  for (size_t i = 0; i < values.size(); ++i) out_ << (i ? "," : "") << values[i];
  out_ << '\n';
}

void CsvWriter::row_text(const std::vector<std::string>& cells) {
  if (cells.size() != n_)
    throw std::logic_error("CSV '" + path_ + "': row has " + std::to_string(cells.size()) +
                           " cells, header has " + std::to_string(n_));
  for (size_t i = 0; i < cells.size(); ++i) out_ << (i ? "," : "") << cells[i];
  out_ << '\n';
}

}  // namespace lapfov::app

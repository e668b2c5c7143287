#pragma once
#include <stdexcept>
#include <string>

namespace lapfov::data {

/// Bad or unreadable input data. The message names the file, the group and the field, e.g.
/// "seqs.h5: /sequences/s03/T_base_ee: frame 17 is not a rigid transform (det = -1)".
class DataError : public std::invalid_argument {
 public:
  explicit DataError(const std::string& what) : std::invalid_argument(what) {}
};

}  // namespace lapfov::data

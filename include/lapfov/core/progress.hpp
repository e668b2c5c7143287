#pragma once
// Console progress with rate and ETA for long-running tools (training, rendering, evaluation).
#include <chrono>
#include <cstdint>
#include <ostream>
#include <string>

namespace lapfov::core {

class Progress {
 public:
  /// `total` steps; `unit` names a step in the rate ("frames", "batches"). Prints to `os` at
  /// most every `min_interval_s` and once at finish().
  Progress(std::int64_t total, std::string label, std::string unit, std::ostream& os,
           double min_interval_s = 1.0);

  void advance(std::int64_t n = 1, const std::string& extra = {});
  void finish(const std::string& extra = {});
  double elapsed_s() const;
  std::int64_t done() const { return done_; }

 private:
  void print(const std::string& extra, bool final_line);

  std::int64_t total_;
  std::int64_t done_ = 0;
  std::string label_, unit_;
  std::ostream& os_;
  double min_interval_s_;
  std::chrono::steady_clock::time_point start_, last_print_;
};

/// "1h02m03s" / "4m05s" / "12.3s".
std::string format_duration(double seconds);

}  // namespace lapfov::core

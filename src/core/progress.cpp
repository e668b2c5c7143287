#include "lapfov/core/progress.hpp"

#include <cmath>
#include <cstdio>
#include <utility>

namespace lapfov::core {

Progress::Progress(std::int64_t total, std::string label, std::string unit, std::ostream& os,
                   double min_interval_s)
    : total_(total),
      label_(std::move(label)),
      unit_(std::move(unit)),
      os_(os),
      min_interval_s_(min_interval_s),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::advance(std::int64_t n, const std::string& extra) {
  done_ += n;
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_print_).count() >= min_interval_s_) {
    last_print_ = now;
    print(extra, false);
  }
}

void Progress::finish(const std::string& extra) {
  print(extra, true);
}

void Progress::print(const std::string& extra, bool final_line) {
  const double t = elapsed_s();
  const double rate = t > 0 ? done_ / t : 0.0;
  char buf[256];
  if (final_line) {
    std::snprintf(buf, sizeof buf, "[%s] done %lld %s in %s (%.2f %s/s)", label_.c_str(),
                  static_cast<long long>(done_), unit_.c_str(), format_duration(t).c_str(), rate,
                  unit_.c_str());
  } else {
    const double eta = rate > 0 ? (total_ - done_) / rate : 0.0;
    const double pct = total_ > 0 ? 100.0 * done_ / total_ : 0.0;
    std::snprintf(buf, sizeof buf, "[%s] %lld/%lld %s (%.1f%%), %.2f %s/s, ETA %s", label_.c_str(),
                  static_cast<long long>(done_), static_cast<long long>(total_), unit_.c_str(), pct,
                  rate, unit_.c_str(), format_duration(eta).c_str());
  }
  os_ << buf;
  if (!extra.empty()) os_ << "  " << extra;
  os_ << '\n' << std::flush;
}

std::string format_duration(double seconds) {
  char buf[64];
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  if (seconds < 60) {
    std::snprintf(buf, sizeof buf, "%.1fs", seconds);
  } else if (seconds < 3600) {
    std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(seconds) / 60,
                  static_cast<int>(seconds) % 60);
  } else {
    const int s = static_cast<int>(seconds);
    std::snprintf(buf, sizeof buf, "%dh%02dm%02ds", s / 3600, (s / 60) % 60, s % 60);
  }
  return buf;
}

}  // namespace lapfov::core

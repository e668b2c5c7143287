#pragma once
// Latest-value buffer between threads running at different rates (SPEC §9: perception at the
// camera rate, control at the robot rate). A wait-free triple buffer: the writer fills its own
// slot and publishes it with one atomic exchange; the reader takes the newest published slot with
// one atomic exchange. Neither side blocks, allocates or sees a half-written value; a reader
// that finds nothing new keeps its previous value. One writer thread, one reader thread.
//
// \code
//   LatestValue<Measurement> buf;
//   // perception thread:             // control thread (every tick):
//   buf.write(m);                      Measurement m; if (buf.read(m)) { /* m is new */ }
// \endcode
#include <atomic>
#include <cstdint>
#include <type_traits>

namespace lapfov::robot {

template <typename T>
class LatestValue {
  static_assert(std::is_copy_assignable_v<T>, "LatestValue needs copy-assignable values");

 public:
  LatestValue() = default;
  explicit LatestValue(const T& initial) {
    for (T& s : slots_) s = initial;
  }

  /// Publishes `value` (writer thread only).
  void write(const T& value) noexcept {
    slots_[write_] = value;
    const std::uint8_t prev =
        middle_.exchange(static_cast<std::uint8_t>(write_ | kFresh), std::memory_order_acq_rel);
    write_ = prev & kIndex;
  }

  /// Copies the newest value into `out` if one was published since the last read; returns
  /// whether it did (reader thread only). `out` is untouched otherwise.
  bool read(T& out) noexcept {
    if (!(middle_.load(std::memory_order_acquire) & kFresh)) return false;
    const std::uint8_t prev = middle_.exchange(read_, std::memory_order_acq_rel);
    read_ = prev & kIndex;
    out = slots_[read_];
    return true;
  }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  T slots_[3]{};
  std::uint8_t write_ = 0;               // writer's slot
  std::uint8_t read_ = 1;                // reader's slot
  std::atomic<std::uint8_t> middle_{2};  // published slot | kFresh
};

}  // namespace lapfov::robot

// Preloaded (LD_PRELOAD) into every process of the TSan runs of scripts/sanitize.sh: OpenCV's
// parallel loops run on the calling thread, so TBB's worker pool, which Debian does not build
// with TSan and whose hand-offs TSan cannot see, never starts (scripts/tsan.supp covers the rest).
#include <opencv2/core.hpp>

__attribute__((constructor)) static void lapfov_tsan_opencv_serial() {
  cv::setNumThreads(1);
}

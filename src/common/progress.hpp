#pragma once
// Progress of long commands on stderr: a redrawn bar on a terminal, a line every 10 % otherwise
// (CI logs stay short).
#include <chrono>
#include <cstdio>
#include <string>
#include <unistd.h>

namespace lidvel {

class Progress {
 public:
  Progress(std::string label, size_t total, bool enabled = true)
      : label_(std::move(label)), total_(total), enabled_(enabled), tty_(::isatty(2)),
        start_(std::chrono::steady_clock::now()) {}
  void Update(size_t done) {
    if (!enabled_ || total_ == 0) return;
    const int pct = static_cast<int>(100 * done / total_);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    // Rate and time left from the mean so far (a long bag run's frames cost about the same).
    const double rate = s > 0 ? static_cast<double>(done) / s : 0;
    const double left = rate > 0 ? static_cast<double>(total_ - done) / rate : 0;
    if (tty_) {
      const int width = 30, filled = width * pct / 100;
      std::fprintf(stderr, "\r%s [%s%s] %zu/%zu %5.1fs %.1f/s %.0fs left ", label_.c_str(), std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(), done, total_, s, rate, left);
      if (done == total_) std::fprintf(stderr, "\n");
    } else if (pct / 10 != last_decile_ || done == total_) {
      last_decile_ = pct / 10;
      std::fprintf(stderr, "%s: %zu/%zu (%d%%) %.1fs, %.1f/s, %.0fs left\n", label_.c_str(), done, total_, pct, s, rate, left);
    }
    std::fflush(stderr);
  }

 private:
  std::string label_;
  size_t total_;
  bool enabled_, tty_;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace lidvel

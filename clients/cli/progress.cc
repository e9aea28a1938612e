#include "clients/cli/progress.h"

#include <unistd.h>

#include <cstdio>

#include "absl/strings/str_format.h"
#include "clients/cli/output.h"

namespace lightbone::cli {

Progress::Progress(std::string label, size_t total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled && total > 0),
      tty_(isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { Finish(); }

std::string Progress::Line() const {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? static_cast<double>(done_) / elapsed : 0;
  std::string line = absl::StrFormat("%s %d/%d", label_, done_, total_);
  if (failed_ > 0) absl::StrAppendFormat(&line, " (%d failed)", failed_);
  absl::StrAppendFormat(&line, " %.1f/s", rate);
  if (done_ < total_ && rate > 0) {
    absl::StrAppend(&line, " ETA ", FormatDuration(static_cast<double>(total_ - done_) / rate));
  } else if (done_ == total_) {
    absl::StrAppend(&line, " in ", FormatDuration(elapsed));
  }
  return line;
}

void Progress::Step(bool failed) {
  std::lock_guard<std::mutex> lock(mu_);
  ++done_;
  if (failed) ++failed_;
  Draw(false);
}

void Progress::Finish() {
  std::lock_guard<std::mutex> lock(mu_);
  if (finished_) return;
  finished_ = true;
  if (!enabled_) return;
  Draw(true);
  if (tty_) std::fputc('\n', stderr);
  std::fflush(stderr);
}

void Progress::Draw(bool force) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (tty_) {
    if (!force && now - last_draw_ < std::chrono::milliseconds(100) && done_ != total_) return;
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(kWidth * done_ / total_);
    std::string bar(filled, '=');
    if (filled < kWidth) bar += '>';
    bar.resize(kWidth, ' ');
    std::fprintf(stderr, "\r[%s] %s\x1b[K", bar.c_str(), Line().c_str());
  } else {
    if (!force && now - last_draw_ < std::chrono::seconds(5)) return;
    std::fprintf(stderr, "%s\n", Line().c_str());
  }
  std::fflush(stderr);
  last_draw_ = now;
}

}  // namespace lightbone::cli

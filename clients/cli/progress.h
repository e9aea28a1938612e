// File: progress.h
//
// Progress of a long CLI phase on stderr: a redrawn bar with count/total, rate and ETA
// when stderr is a terminal, otherwise a plain line every few seconds (for logs and CI).
#ifndef LIGHTBONE_CLIENTS_CLI_PROGRESS_H_
#define LIGHTBONE_CLIENTS_CLI_PROGRESS_H_

#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace lightbone::cli {

class Progress {
 public:
  // `enabled` false prints nothing (e.g. --json with a quiet stderr is still allowed to
  // print; callers decide).
  Progress(std::string label, size_t total, bool enabled = true);
  ~Progress();

  // One more item done (thread-safe).
  void Step(bool failed);
  // Ends the bar with a final line.
  void Finish();

  // "label 12/395 (1 failed) 3.1/s ETA 2m03s" for the current counts.
  std::string Line() const;

 private:
  void Draw(bool force);

  std::string label_;
  size_t total_;
  bool enabled_;
  bool tty_;
  size_t done_ = 0;
  size_t failed_ = 0;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
  mutable std::mutex mu_;
};

}  // namespace lightbone::cli

#endif  // LIGHTBONE_CLIENTS_CLI_PROGRESS_H_

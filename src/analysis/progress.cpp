#include "analysis/progress.hpp"

#include <unistd.h>

#include <cstdlib>
#include <string>

namespace polydem::app {

namespace {

bool launcher_stdout_is_terminal() {
  // The parent of a rank that Open MPI's mpirun starts on its own node is mpirun (on other nodes
  // its daemon, whose stdout is no terminal).
  const std::string link = "/proc/" + std::to_string(static_cast<long>(::getppid())) + "/fd/1";
  char target[256] = {};
  const ssize_t n = ::readlink(link.c_str(), target, sizeof(target) - 1);
  if (n <= 0) return false;
  const std::string to(target, static_cast<std::size_t>(n));
  return to.rfind("/dev/pts/", 0) == 0 || to.rfind("/dev/tty", 0) == 0;
}

bool decide_stdout_is_terminal() {
  if (!::isatty(STDOUT_FILENO)) return false;
  if (std::getenv("OMPI_COMM_WORLD_SIZE")) return launcher_stdout_is_terminal();
  return true;
}

}  // namespace

bool stdout_is_terminal() {
  static const bool terminal = decide_stdout_is_terminal();
  return terminal;
}

void clear_progress_line() {
  if (!stdout_is_terminal()) return;
  std::printf("\r\033[K");
  std::fflush(stdout);
}

std::optional<double> eta_seconds(double elapsed, double from, double now) {
  if (now >= 1.0) return 0.0;
  if (!(now > from) || !(elapsed > 0.0)) return std::nullopt;
  return elapsed * (1.0 - now) / (now - from);
}

ProgressReporter::ProgressReporter(std::string what, std::size_t total, bool terminal, double quiet_seconds,
                                   std::FILE* out)
    : what_(std::move(what)), total_(total), terminal_(terminal), quiet_seconds_(quiet_seconds), out_(out),
      start_(std::chrono::steady_clock::now()), last_(start_) {}

double ProgressReporter::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void ProgressReporter::update(std::size_t done) {
  if (total_ == 0) return;
  const double fraction = static_cast<double>(done) / static_cast<double>(total_);
  if (terminal_) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::seconds(1)) return;
    last_ = now;
    std::fprintf(out_, "\r\033[K  %s: %zu of %zu (%.0f %%), %.0f s", what_.c_str(), done, total_, 100.0 * fraction,
                 elapsed());
    std::fflush(out_);
    shown_ = true;
    return;
  }
  const int tenths = static_cast<int>(10.0 * fraction);
  if (tenths <= tenths_shown_) return;
  tenths_shown_ = tenths;
  if (tenths >= 10 || elapsed() < quiet_seconds_) return;  // the last tenth: finish() says it
  std::fprintf(out_, "  %s: %zu of %zu (%.0f %%), %.0f s\n", what_.c_str(), done, total_, 100.0 * fraction, elapsed());
  std::fflush(out_);
  shown_ = true;
}

void ProgressReporter::finish() {
  if (terminal_ && shown_) std::fprintf(out_, "\r\033[K");
  if (shown_ || elapsed() >= quiet_seconds_) std::fprintf(out_, "  %s: %zu in %.0f s\n", what_.c_str(), total_, elapsed());
  std::fflush(out_);
}

}  // namespace polydem::app

#include "app/signals.hpp"

#include <atomic>
#include <csignal>

namespace polydem::app {

namespace {

// Lock-free, so the handler touches no lock (static_assert below).
std::atomic<int> pending_signal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the stop flag must be lock-free for a signal handler");

extern "C" void on_stop_signal(int signal) {
  int none = 0;
  if (!pending_signal.compare_exchange_strong(none, signal)) {
    // Already stopping and asked again: give the signal its default meaning.
    std::signal(signal, SIG_DFL);
    std::raise(signal);
  }
}

}  // namespace

void install_stop_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;  // a write interrupted by the signal resumes instead of failing
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

bool stop_requested() { return pending_signal.load() != 0; }
int stop_signal() { return pending_signal.load(); }

std::string stop_signal_name() { return signal_name(pending_signal.load()); }

std::string signal_name(int signal) {
  switch (signal) {
    case SIGTERM: return "SIGTERM";
    case SIGINT: return "SIGINT";
    default: return "";
  }
}

void clear_stop_request() { pending_signal.store(0); }

bool stop_requested_on_any_rank(MPI_Comm comm) { return stop_signal_on_any_rank(comm) != 0; }

int stop_signal_on_any_rank(MPI_Comm comm) {
  int mine = pending_signal.load(), any = 0;
  MPI_Allreduce(&mine, &any, 1, MPI_INT, MPI_MAX, comm);
  return any;
}

}  // namespace polydem::app

#pragma once
/// \file stop_signals.hpp
/// SIGINT and SIGTERM handled for as long as an object lives (a run, a study): `handler` is
/// installed with SA_RESETHAND, so a second signal ends the process at once, and the previous
/// handlers come back at destruction. The handler itself must only record the signal.
#include <signal.h>

namespace lamiflow::reports {

class ScopedStopSignals {
 public:
  explicit ScopedStopSignals(void (*handler)(int)) {
    struct sigaction sa {};
    sa.sa_handler = handler;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &sa, &m_old_int);
    sigaction(SIGTERM, &sa, &m_old_term);
  }
  ~ScopedStopSignals() {
    sigaction(SIGINT, &m_old_int, nullptr);
    sigaction(SIGTERM, &m_old_term, nullptr);
  }
  ScopedStopSignals(const ScopedStopSignals&) = delete;
  ScopedStopSignals& operator=(const ScopedStopSignals&) = delete;

 private:
  struct sigaction m_old_int {}, m_old_term {};
};

}  // namespace lamiflow::reports

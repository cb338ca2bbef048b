#include "common/interrupt.hpp"

#include <csignal>
#include <string>

namespace lidvel {

namespace {

volatile std::sig_atomic_t g_signal = 0;

extern "C" void OnSignal(int s) { g_signal = s; }

}  // namespace

Interrupted::Interrupted(int signal)
    : std::runtime_error("interrupted by signal " + std::to_string(signal) + (signal == SIGINT ? " (SIGINT)" : signal == SIGTERM ? " (SIGTERM)" : "") +
                         "; partial output removed"),
      signal_(signal) {}

void InstallInterruptHandlers() {
  struct sigaction sa = {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int InterruptSignal() { return g_signal; }

void ThrowIfInterrupted() {
  if (const int s = g_signal; s != 0) throw Interrupted(s);
}

}  // namespace lidvel

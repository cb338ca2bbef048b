#pragma once
// Ctrl-C and SIGTERM as a request, not a kill: the handler only records the signal (the one
// async-signal-safe thing to do); long loops poll it between frames and throw Interrupted, whose
// unwinding runs the destructors that remove half-written output (StagedDirectory's .partial/).
#include <stdexcept>

namespace lidvel {

class Interrupted : public std::runtime_error {
 public:
  explicit Interrupted(int signal);
  int signal() const { return signal_; }

 private:
  int signal_;
};

// SIGINT and SIGTERM set the flag; a second signal of the same kind kills as usual (SA_RESETHAND),
// so a stuck run can still be stopped.
void InstallInterruptHandlers();
// The signal received since the handlers were installed, 0 if none.
int InterruptSignal();
// Throws Interrupted when a signal arrived; called once per frame by the long loops.
void ThrowIfInterrupted();

}  // namespace lidvel

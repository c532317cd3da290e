#include "handtrack/common/stop_signal.hpp"

namespace handtrack {
namespace {

// A signal handler can only reach a flag of static storage: the one piece of process-wide
// state here, written only by the handler.
volatile std::sig_atomic_t stopSignal = 0;

void onSignal(int signal) { stopSignal = signal; }

void install(int signal, struct sigaction* previous) {
  struct sigaction a {};
  a.sa_handler = onSignal;
  sigemptyset(&a.sa_mask);
  // Interrupted reads and writes resume; the handler is reset after its first signal, so a
  // second Ctrl-C ends a program that does not stop in time.
  a.sa_flags = SA_RESTART | SA_RESETHAND;
  sigaction(signal, &a, previous);
}

}  // namespace

StopSignals::StopSignals() {
  stopSignal = 0;
  install(SIGINT, &previousInt_);
  install(SIGTERM, &previousTerm_);
}

StopSignals::~StopSignals() {
  sigaction(SIGINT, &previousInt_, nullptr);
  sigaction(SIGTERM, &previousTerm_, nullptr);
}

int StopSignals::received() const { return stopSignal; }

std::string StopSignals::name(int signal) {
  if (signal == SIGINT) return "SIGINT";
  if (signal == SIGTERM) return "SIGTERM";
  return "signal " + std::to_string(signal);
}

}  // namespace handtrack

// SIGINT (Ctrl-C) and SIGTERM as a request to stop: `handtrack track` then ends at the next
// frame boundary, finishes its outputs (the overlay video's trailer included), prints its
// summary and exits 0. A second signal ends the program at once, as usual.
#pragma once
#include <csignal>
#include <string>

namespace handtrack {

class StopSignals {
 public:
  // Installs the handlers; the destructor restores the ones before.
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  // The signal that asked to stop (SIGINT, SIGTERM), or 0 while none has.
  int received() const;
  // "SIGINT", "SIGTERM" or "signal N".
  static std::string name(int signal);

 private:
  struct sigaction previousInt_ {}, previousTerm_ {};
};

}  // namespace handtrack

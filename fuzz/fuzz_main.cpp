// libFuzzer's entry for one target, chosen at build time (HANDTRACK_FUZZ_TARGET).
#include <cstdio>
#include <cstdlib>

#include "fuzz_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const handtrack::fuzz::Target& t = handtrack::fuzz::target(HANDTRACK_FUZZ_TARGET);
  const std::string finding = handtrack::fuzz::check(t, data, size);
  if (!finding.empty()) {
    std::fprintf(stderr, "%s\n", finding.c_str());
    std::abort();  // libFuzzer keeps the input as a crash
  }
  return 0;
}

// The fuzz targets: every parser of outside input, fed one input as `handtrack` would read
// it (a file, a folder or a string). The contract they check: a parser either succeeds or
// throws handtrack::Error, whose message names the input; anything else escaping (OpenCV's,
// the JSON library's or the standard library's exceptions) is a finding, and so is any crash
// or sanitizer report. Used by the libFuzzer mains (fuzz_main.cpp) and by the regression test
// that replays fuzz/regressions/ in the ordinary build.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace handtrack::fuzz {

struct Target {
  std::string name;  // fuzz/corpus/NAME, fuzz/regressions/NAME, build-fuzz/fuzz/fuzz_NAME
  void (*parse)(const std::string& input);
};

const std::vector<Target>& targets();
const Target& target(const std::string& name);  // throws std::out_of_range if unknown

// Runs the target on the input: "" when it kept the contract, else what escaped.
std::string check(const Target& t, const uint8_t* data, size_t size);

}  // namespace handtrack::fuzz

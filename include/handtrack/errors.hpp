// The one error type that reaches the user: what went wrong, and where (file, key, device).
#pragma once
#include <stdexcept>
#include <string>

namespace handtrack {

// Thrown for bad input (files, keys, values, devices). main() turns it into one line on
// stderr and a non-zero exit, so the message must stand on its own: name the thing and
// say what is wrong with it.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// "FILE: key 'KEY': WHAT" — the shape every file-related message takes.
[[noreturn]] void throwFileError(const std::string& file, const std::string& key,
                                 const std::string& what);

}  // namespace handtrack

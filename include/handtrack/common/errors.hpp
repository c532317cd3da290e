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

// What a foreign exception says, in one line (OpenCV's error text without its file/line
// decoration, else what()).
std::string describeForeign(const std::exception& e);

// Runs `parse` and turns any other exception escaping it (OpenCV's, the JSON library's, the
// standard library's, bad_alloc) into an Error naming `source`: every loader of outside
// input ends either with its result or with a message that says which file is at fault.
template <typename F>
auto namingSource(const std::string& source, F&& parse) -> decltype(parse()) {
  try {
    return parse();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(source + ": unreadable (" + describeForeign(e) + ")");
  }
}

// "FILE: key 'KEY': WHAT" — the shape every file-related message takes.
[[noreturn]] void throwFileError(const std::string& file, const std::string& key,
                                 const std::string& what);

}  // namespace handtrack

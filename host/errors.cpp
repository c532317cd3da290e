#include "handtrack/errors.hpp"

namespace handtrack {

void throwFileError(const std::string& file, const std::string& key, const std::string& what) {
  std::string msg = file;
  if (!key.empty()) msg += ": key '" + key + "'";
  msg += ": " + what;
  throw Error(msg);
}

}  // namespace handtrack

#include "handtrack/common/errors.hpp"

#include <opencv2/core.hpp>

namespace handtrack {

std::string describeForeign(const std::exception& e) {
  const auto* cv = dynamic_cast<const cv::Exception*>(&e);
  std::string s = cv ? cv->err : e.what();
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

void throwFileError(const std::string& file, const std::string& key, const std::string& what) {
  std::string msg = file;
  if (!key.empty()) msg += ": key '" + key + "'";
  msg += ": " + what;
  throw Error(msg);
}

}  // namespace handtrack

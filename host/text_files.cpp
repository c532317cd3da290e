#include "handtrack/text_files.hpp"

#include <algorithm>
#include <fstream>
#include <sstream>

#include "handtrack/errors.hpp"

namespace handtrack {

std::string readTextFile(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throwFileError(path, "", "cannot open " + what);
  std::stringstream ss;  // not istreambuf_iterator: GCC 12 warns falsely on it
  ss << in.rdbuf();
  return ss.str();
}

void checkYamlText(const std::string& text, const std::string& source) {
  // '---' may come only before the first key, after blank lines, comments and the %YAML
  // line (fuzz/regressions/*/timeout-*); a key is never empty (fuzz/regressions/calibration).
  bool begun = false;
  int line = 1;
  for (size_t at = 0; at < text.size(); ++line) {
    const size_t end = std::min(text.find('\n', at), text.size());
    const size_t first = text.find_first_not_of(" \t\r", at);
    const bool blank = first == std::string::npos || first >= end;
    if (text.compare(at, 3, "---") == 0) {
      if (begun)
        throwFileError(source, "", "not valid YAML: line " + std::to_string(line) +
                                       ": a second document ('---'); one document per file");
      begun = true;
    } else if (!blank && text[first] == ':') {
      throwFileError(source, "", "not valid YAML: line " + std::to_string(line) + ": a value without a key (':')");
    } else if (!blank && text[first] != '#' && text[first] != '%') {
      begun = true;
    }
    at = end + 1;
  }
}

cv::FileStorage openYamlText(const std::string& text, const std::string& source,
                             const std::string& what) {
  checkYamlText(text, source);
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    // OpenCV's own message is long and names OpenCV's source; keep only its reason.
    throwFileError(source, "", "not a valid YAML " + what + " (" + std::string(e.err) + ")");
  }
  if (!fs.isOpened()) throwFileError(source, "", "not a valid YAML " + what);
  return fs;
}

}  // namespace handtrack

#include "handtrack/text_files.hpp"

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

cv::FileStorage openYamlText(const std::string& text, const std::string& source,
                             const std::string& what) {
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

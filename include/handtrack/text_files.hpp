// Reading the project's text inputs (hand, config, robot and kernel files) with the one
// error shape every loader uses: "FILE: what is wrong".
#pragma once
#include <opencv2/core.hpp>
#include <string>

namespace handtrack {

// The whole file; throws handtrack::Error "PATH: cannot open WHAT" when it cannot be read.
std::string readTextFile(const std::string& path, const std::string& what);

// YAML text opened for reading; `source` names it and `what` says what it should be
// ("hand file", "config") in the message of the handtrack::Error thrown when it is not YAML.
cv::FileStorage openYamlText(const std::string& text, const std::string& source,
                             const std::string& what);

}  // namespace handtrack

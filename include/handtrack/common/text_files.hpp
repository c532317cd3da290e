// Reading the project's text inputs (hand, config, robot and kernel files) with the one
// error shape every loader uses: "FILE: what is wrong".
#pragma once
#include <opencv2/core.hpp>
#include <string>

namespace handtrack {

// The whole file; throws handtrack::Error "PATH: cannot open WHAT" when it cannot be read.
std::string readTextFile(const std::string& path, const std::string& what);

// Refuses (handtrack::Error naming `source` and the line) the text OpenCV 4.6's YAML parser
// was found by fuzzing to loop on without end, by allowing only the block YAML the project's
// files are written in: one document ('---' alone on its line, once), the %YAML line before
// it, and then lines that are "key: value" (key not empty), "- item", comments, or the
// continuation of a '[...]' / '{...}' list opened on an earlier line; no control characters.
// openYamlText calls it; loaders that give OpenCV a path call it on the file's text first.
void checkYamlText(const std::string& text, const std::string& source);

// YAML text opened for reading; `source` names it and `what` says what it should be
// ("hand file", "config") in the message of the handtrack::Error thrown when it is not YAML.
cv::FileStorage openYamlText(const std::string& text, const std::string& source,
                             const std::string& what);

}  // namespace handtrack

// Reading the project's text inputs (hand, config, robot and kernel files) with the one
// error shape every loader uses: "FILE: what is wrong".
#pragma once
#include <opencv2/core.hpp>
#include <string>

namespace handtrack {

// The whole file; throws handtrack::Error "PATH: cannot open WHAT" when it cannot be read.
std::string readTextFile(const std::string& path, const std::string& what);

// Refuses (handtrack::Error naming `source` and the line) the YAML text OpenCV 4.6's parser
// loops on without end, found by fuzzing: a second document marker ('---' after the
// document began) and an empty key (a line whose first character is ':'). Neither has a
// place in the project's files. openYamlText calls it; loaders that give OpenCV a path
// call it on the file's text first.
void checkYamlText(const std::string& text, const std::string& source);

// YAML text opened for reading; `source` names it and `what` says what it should be
// ("hand file", "config") in the message of the handtrack::Error thrown when it is not YAML.
cv::FileStorage openYamlText(const std::string& text, const std::string& source,
                             const std::string& what);

}  // namespace handtrack

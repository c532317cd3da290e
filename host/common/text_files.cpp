#include "handtrack/common/text_files.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>
#include <vector>

#include "handtrack/common/errors.hpp"

namespace handtrack {

std::string readTextFile(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throwFileError(path, "", "cannot open " + what);
  std::stringstream ss;  // not istreambuf_iterator: GCC 12 warns falsely on it
  ss << in.rdbuf();
  return ss.str();
}

namespace {

[[noreturn]] void notYaml(const std::string& source, int line, const std::string& why) {
  throwFileError(source, "", "not valid YAML: line " + std::to_string(line) + ": " + why);
}

// One line of block YAML as the project writes it, outside any flow collection: what it holds
// and how the flow depth ('[' and '{' not yet closed) changes over it. Quoted text and
// comments are skipped.
struct LineShape {
  bool key = false;   // "key: value" or "key:" at this line's top level
  bool emptyKey = false;
  int depthChange = 0;
  bool closesTooMuch = false;  // a ']' or '}' with nothing open
};

LineShape shapeOf(const std::string& text, size_t first, size_t end, int depth) {
  LineShape shape;
  char quote = 0;
  int d = depth;
  for (size_t i = first; i < end; ++i) {
    const char c = text[i];
    if (quote) {
      if (c == quote) quote = 0;
      continue;
    }
    if (c == '"' || c == '\'') quote = c;
    else if (c == '#' && (i == first || text[i - 1] == ' ' || text[i - 1] == '\t')) break;
    else if (c == '[' || c == '{') ++d;
    else if (c == ']' || c == '}') {
      if (--d < 0) shape.closesTooMuch = true;
    } else if (c == ':' && d == 0 && (i + 1 == end || text[i + 1] == ' ' || text[i + 1] == '\t' || text[i + 1] == '\r')) {
      if (!shape.key) shape.emptyKey = text.find_first_not_of(" \t-", first) == i;
      shape.key = true;
    }
  }
  shape.depthChange = d - depth;
  return shape;
}

}  // namespace

void checkYamlText(const std::string& text, const std::string& source) {
  // OpenCV 4.6's YAML parser loops without end on some text that is not YAML
  // (fuzz/regressions/*/timeout-*): a second '---', an empty key, a line that is neither
  // "key: value" nor "- item" (a stray word, binary bytes), a document marker or %YAML line
  // with more on it. The project's files are block maps of "key: value" lines with flow
  // lists that may run over several lines; anything else is refused here, with its line.
  bool begun = false;
  int depth = 0;  // flow collections open from earlier lines
  std::vector<size_t> indents;  // indentation of the enclosing block levels, outermost first
  int line = 1;
  for (size_t at = 0; at < text.size(); ++line) {
    const size_t end = std::min(text.find('\n', at), text.size());
    for (size_t i = at; i < end; ++i) {
      const auto c = static_cast<unsigned char>(text[i]);
      if ((c < 0x20 && c != '\t' && c != '\r') || c == 0x7f)
        notYaml(source, line, "a control character (byte " + std::to_string(c) + "): not text");
    }
    const size_t first = text.find_first_not_of(" \t\r", at);
    const bool blank = first == std::string::npos || first >= end;
    const std::string rest = blank ? "" : text.substr(first, end - first);
    const auto onlySpaceAfter = [&](size_t n) {
      return rest.find_first_not_of(" \t\r", n) == std::string::npos;
    };
    if (blank || (depth == 0 && rest[0] == '#')) {
      // nothing to check
    } else if (depth == 0 && rest.compare(0, 3, "---") == 0) {
      if (begun) notYaml(source, line, "a second document ('---'); one document per file");
      if (!onlySpaceAfter(3)) notYaml(source, line, "text after the document marker '---'");
      begun = true;
    } else if (depth == 0 && rest[0] == '%') {
      if (begun || rest.compare(0, 5, "%YAML") != 0)
        notYaml(source, line, "a directive ('%') other than the %YAML line before the document");
      size_t n = 5;
      if (n < rest.size() && (rest[n] == ':' || rest[n] == ' ')) ++n;
      if (rest.compare(n, 2, "1.") != 0) notYaml(source, line, "the %YAML line is not '%YAML:1.x'");
      n += 2;
      while (n < rest.size() && std::isdigit(static_cast<unsigned char>(rest[n]))) ++n;
      if (!onlySpaceAfter(n)) notYaml(source, line, "text after the %YAML version");
    } else {
      const LineShape shape = shapeOf(text, first, end, depth);
      if (shape.closesTooMuch) notYaml(source, line, "a ']' or '}' that closes nothing");
      if (depth == 0) {
        const size_t indent = first - at;
        if (text.find('\t', at) < first) notYaml(source, line, "a tab in the indentation");
        if (indents.empty() || indent > indents.back()) {
          indents.push_back(indent);
        } else {
          while (!indents.empty() && indents.back() > indent) indents.pop_back();
          if (indents.empty() || indents.back() != indent)
            notYaml(source, line, "indented to no enclosing level");
        }
        const bool item = rest[0] == '-' && (rest.size() == 1 || rest[1] == ' ' || rest[1] == '\t' || rest[1] == '\r');
        if (shape.emptyKey || (!item && rest[0] == ':')) notYaml(source, line, "a value without a key (':')");
        if (!item && !shape.key) notYaml(source, line, "neither 'key: value' nor '- item'");
      }
      depth += shape.depthChange;
      begun = true;
    }
    at = end + 1;
  }
  if (depth > 0) notYaml(source, line - 1, "a '[' or '{' never closed");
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

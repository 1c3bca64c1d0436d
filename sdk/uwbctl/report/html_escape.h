// Escaping of text placed into HTML or SVG (element content and double-quoted attribute values).
// Host-only. Thread-safety: plain function.
#pragma once

#include <string>
#include <string_view>

namespace uwb {

// Replaces & < > " ' with character references; bytes that are not valid in an HTML document
// (C0 controls other than tab, LF, CR; DEL) become U+FFFD. Every other byte is copied.
std::string HtmlEscape(std::string_view text);

}  // namespace uwb

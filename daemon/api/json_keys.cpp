// FindDuplicateJsonKey: one pass over the JSON text with an explicit stack (no recursion).
#include "daemon/api/json_keys.h"

#include <set>
#include <vector>

#include "daemon/api/rest_binding.h"

namespace uwb {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;

namespace {
// The message type whose fields name the members of a JSON object of type `d` (null: none, e.g. the
// well-known types, whose JSON forms are special).
const Descriptor* FieldsOf(const Descriptor* d) {
  return d != nullptr && d->full_name().rfind("google.protobuf.", 0) != 0 ? d : nullptr;
}
}  // namespace

bool FindDuplicateJsonKey(std::string_view json, std::string* where, const google::protobuf::Descriptor* type) {
  struct Frame {
    bool object;
    std::string path;
    std::set<std::string, std::less<>> keys;
    size_t index = 0;  // arrays: the element being read
    const Descriptor* type = nullptr;       // objects: the message whose fields the keys name
    const Descriptor* elements = nullptr;   // arrays: the message type of the elements
    const Descriptor* map_values = nullptr; // objects of a map field: the message type of the values
  };
  // What the value about to be read is, from the key (or array) it belongs to.
  const Descriptor* next_type = FieldsOf(type);
  const Descriptor* next_map_values = nullptr;
  bool next_is_map = false;
  constexpr size_t kMaxDepth = 1000;
  std::vector<Frame> stack;
  size_t i = 0;
  const size_t n = json.size();
  auto skip_ws = [&] {
    while (i < n && (json[i] == ' ' || json[i] == '\t' || json[i] == '\r' || json[i] == '\n')) ++i;
  };
  auto hex4 = [&](size_t at, uint32_t* v) {
    if (at + 4 > n) return false;
    *v = 0;
    for (size_t k = at; k < at + 4; ++k) {
      const char c = json[k];
      int h = -1;
      if (c >= '0' && c <= '9') h = c - '0';
      else if (c >= 'a' && c <= 'f') h = c - 'a' + 10;
      else if (c >= 'A' && c <= 'F') h = c - 'A' + 10;
      if (h < 0) return false;
      *v = *v * 16 + static_cast<uint32_t>(h);
    }
    return true;
  };
  auto put_utf8 = [](uint32_t cp, std::string* out) {
    if (cp < 0x80) {
      out->push_back(static_cast<char>(cp));
    } else if (cp < 0x800) {
      out->push_back(static_cast<char>(0xC0 | (cp >> 6)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else if (cp < 0x10000) {
      out->push_back(static_cast<char>(0xE0 | (cp >> 12)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else {
      out->push_back(static_cast<char>(0xF0 | (cp >> 18)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    }
  };
  // A string at json[i] == '"', unescaped into *out; i moves past the closing quote.
  auto read_string = [&](std::string* out) {
    out->clear();
    ++i;
    while (i < n) {
      const char c = json[i];
      if (c == '"') {
        ++i;
        return true;
      }
      if (static_cast<unsigned char>(c) < 0x20) return false;
      if (c != '\\') {
        out->push_back(c);
        ++i;
        continue;
      }
      if (i + 1 >= n) return false;
      const char e = json[i + 1];
      i += 2;
      switch (e) {
        case '"': out->push_back('"'); break;
        case '\\': out->push_back('\\'); break;
        case '/': out->push_back('/'); break;
        case 'b': out->push_back('\b'); break;
        case 'f': out->push_back('\f'); break;
        case 'n': out->push_back('\n'); break;
        case 'r': out->push_back('\r'); break;
        case 't': out->push_back('\t'); break;
        case 'u': {
          uint32_t cp = 0;
          if (!hex4(i, &cp)) return false;
          i += 4;
          if (cp >= 0xD800 && cp <= 0xDBFF && i + 6 <= n && json[i] == '\\' && json[i + 1] == 'u') {
            uint32_t lo = 0;
            if (hex4(i + 2, &lo) && lo >= 0xDC00 && lo <= 0xDFFF) {
              cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
              i += 6;
            }
          }
          put_utf8(cp, out);
          break;
        }
        default: return false;
      }
    }
    return false;
  };
  enum class Want { kValue, kKey, kAfterValue };
  Want want = Want::kValue;
  std::string path;  // of the value about to be read
  std::string text;
  for (;;) {
    skip_ws();
    switch (want) {
      case Want::kValue: {
        if (i >= n) return false;
        const char c = json[i];
        if (c == '{' || c == '[') {
          if (stack.size() >= kMaxDepth) return false;
          Frame f{c == '{', path, {}, 0, nullptr, nullptr, nullptr};
          if (c == '{' && next_is_map) f.map_values = next_map_values;
          else if (c == '{') f.type = next_type;
          else f.elements = next_type;
          stack.push_back(std::move(f));
          next_type = stack.back().elements;  // the first element's
          next_is_map = false;
          ++i;
          skip_ws();
          if (i < n && json[i] == (c == '{' ? '}' : ']')) {
            ++i;
            stack.pop_back();
            want = Want::kAfterValue;
          } else if (c == '{') {
            want = Want::kKey;
          } else {
            path = stack.back().path + "[0]";
          }
          continue;
        }
        if (c == '"') {
          if (!read_string(&text)) return false;
        } else {
          const size_t start = i;
          while (i < n && std::string_view(",]} \t\r\n").find(json[i]) == std::string_view::npos) ++i;
          if (i == start) return false;
        }
        want = Want::kAfterValue;
        continue;
      }
      case Want::kKey: {
        if (i >= n || json[i] != '"' || !read_string(&text)) return false;
        Frame& top = stack.back();
        path = top.path.empty() ? text : top.path + "." + text;
        // Members of a message name its fields by proto or JSON name: both count as one key.
        const FieldDescriptor* field = top.type != nullptr ? FindFieldByAnyName(top.type, text) : nullptr;
        const std::string& canonical = field != nullptr ? field->name() : text;
        if (!top.keys.insert(canonical).second) {
          *where = canonical == text ? path : path + " (= " + canonical + ")";
          return true;
        }
        next_type = top.map_values;
        next_is_map = false;
        next_map_values = nullptr;
        if (field != nullptr && field->is_map()) {
          next_is_map = true;
          next_map_values = FieldsOf(field->message_type()->map_value()->message_type());
        } else if (field != nullptr) {
          next_type = FieldsOf(field->message_type());
        }
        skip_ws();
        if (i >= n || json[i] != ':') return false;
        ++i;
        want = Want::kValue;
        continue;
      }
      case Want::kAfterValue: {
        if (stack.empty()) return false;  // the whole text was read: no duplicate
        if (i >= n) return false;
        Frame& top = stack.back();
        const char c = json[i++];
        if (c == ',') {
          if (top.object) {
            want = Want::kKey;
          } else {
            path = top.path + "[" + std::to_string(++top.index) + "]";
            next_type = top.elements;
            next_is_map = false;
            want = Want::kValue;
          }
        } else if (c == (top.object ? '}' : ']')) {
          stack.pop_back();
        } else {
          return false;
        }
        continue;
      }
    }
  }
}

}  // namespace uwb

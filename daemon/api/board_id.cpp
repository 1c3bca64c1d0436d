#include "daemon/api/board_id.h"

#include <google/protobuf/util/json_util.h>

#include <charconv>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "uwb/v1/common.pb.h"

namespace uwb {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;
using Json = nlohmann::ordered_json;

bool IsWellKnown(const Descriptor* d) { return d->full_name().rfind("google.protobuf.", 0) == 0; }

// The field of `d` a JSON member names (proto or JSON name); null if none.
const FieldDescriptor* FieldOf(const Descriptor* d, const std::string& key) {
  if (const FieldDescriptor* f = d->FindFieldByName(key)) return f;
  for (int i = 0; i < d->field_count(); ++i) {
    if (d->field(i)->json_name() == key) return d->field(i);
  }
  return nullptr;
}

// Visits every board-id value (string or number; not null) of `j`, a JSON object of message `d`.
// visit(value, path) returns false to stop; Walk returns false then.
template <typename F>
bool Walk(Json& j, const Descriptor* d, const std::string& path, F& visit) {
  if (!j.is_object() || IsWellKnown(d)) return true;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const FieldDescriptor* f = FieldOf(d, it.key());
    if (f == nullptr) continue;
    const std::string at = path.empty() ? it.key() : path + "." + it.key();
    Json& v = it.value();
    if (f->is_map()) {
      const FieldDescriptor* value = f->message_type()->map_value();
      if (value->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE || !v.is_object()) continue;
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!Walk(m.value(), value->message_type(), at + "." + m.key(), visit)) return false;
      }
      continue;
    }
    const bool id = IsBoardIdField(f);
    const bool message = f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE && !id;
    if (!id && !message) continue;
    auto one = [&](Json& e, const std::string& p) {
      if (message) return Walk(e, f->message_type(), p, visit);
      return e.is_null() || visit(e, p);
    };
    if (f->is_repeated() && v.is_array()) {
      for (size_t i = 0; i < v.size(); ++i) {
        if (!one(v[i], at + "[" + std::to_string(i) + "]")) return false;
      }
    } else if (!one(v, at)) {
      return false;
    }
  }
  return true;
}

}  // namespace

std::string BoardIdText(uint64_t id) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(id));
  return buf;
}

bool ParseBoardId(std::string_view s, uint64_t* id) {
  int base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    s.remove_prefix(2);
    if (s.size() > 16) return false;
    base = 16;
  }
  if (s.empty()) return false;
  for (char c : s) {
    const bool digit = c >= '0' && c <= '9';
    const bool hex = (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
    if (!digit && !(base == 16 && hex)) return false;
  }
  uint64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v, base);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return false;
  *id = v;
  return true;
}

bool IsBoardIdField(const FieldDescriptor* f) {
  return f != nullptr && f->options().GetExtension(::uwb::v1::api::board_id);
}

std::string ApiMessageToJson(const google::protobuf::Message& msg) {
  std::string out;
  google::protobuf::util::JsonPrintOptions opts;
  opts.preserve_proto_field_names = true;
  opts.always_print_primitive_fields = true;
  if (!google::protobuf::util::MessageToJsonString(msg, &out, opts).ok()) return "{}";
  Json j = Json::parse(out, nullptr, false);
  if (j.is_discarded()) return out;
  bool changed = false;
  auto to_hex = [&changed](Json& v, const std::string&) {
    uint64_t id = 0;
    if (v.is_string() && ParseBoardId(v.get<std::string>(), &id)) {
      v = BoardIdText(id);
      changed = true;
    } else if (v.is_number_unsigned()) {
      v = BoardIdText(v.get<uint64_t>());
      changed = true;
    }
    return true;
  };
  Walk(j, msg.GetDescriptor(), "", to_hex);
  return changed ? j.dump(-1, ' ', false, Json::error_handler_t::replace) : out;
}

Result<std::string> BoardIdsToDecimal(std::string_view json, const Descriptor* type) {
  Json j = Json::parse(json.begin(), json.end(), nullptr, false);
  if (j.is_discarded()) return std::string(json);  // also number overflow (1e400): the protobuf parser reports it
  bool changed = false;
  std::string bad;
  auto to_decimal = [&](Json& v, const std::string& path) {
    if (!v.is_string()) return true;  // numbers: the protobuf parser checks them
    const std::string text = v.get<std::string>();
    uint64_t id = 0;
    if (!ParseBoardId(text, &id)) {
      const std::string shown = text.size() > 40 ? text.substr(0, 40) + "..." : text;
      bad = path + ": \"" + shown + "\" is not " + kBoardIdForms;
      return false;
    }
    if (text.size() > 1 && (text[1] == 'x' || text[1] == 'X')) {
      v = std::to_string(id);
      changed = true;
    }
    return true;
  };
  if (!Walk(j, type, "", to_decimal)) return Status(StatusCode::kInvalidArgument, bad);
  if (!changed) return std::string(json);
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

std::string BoardIdOpenApi(std::string_view swagger) {
  Json doc = Json::parse(swagger.begin(), swagger.end(), nullptr, false);
  if (!doc.is_object()) return std::string(swagger);
  const auto* pool = google::protobuf::DescriptorPool::generated_pool();
  auto mark = [](Json& schema) {
    Json& s = schema.contains("items") ? schema["items"] : schema;
    s["format"] = "board-id";
    s["pattern"] = "^(0[xX][0-9a-fA-F]{1,16}|[0-9]{1,20})$";
    s["example"] = "0xdeca000000000001";
    const std::string note =
        "Board id: responses give \"0x\" + 16 lower-case hex digits; requests may use decimal too.";
    const std::string d = schema.value("description", "");
    schema["description"] = d.empty() ? note : d + " " + note;
  };
  if (doc.contains("definitions")) {
    for (auto it = doc["definitions"].begin(); it != doc["definitions"].end(); ++it) {
      if (it.key().rfind("api", 0) != 0 || !it.value().contains("properties")) continue;
      const Descriptor* d = pool->FindMessageTypeByName("uwb.v1.api." + it.key().substr(3));
      if (d == nullptr) continue;
      for (auto p = it.value()["properties"].begin(); p != it.value()["properties"].end(); ++p) {
        if (IsBoardIdField(FieldOf(d, p.key()))) mark(p.value());
      }
    }
  }
  if (doc.contains("paths")) {
    for (auto& [path, ops] : doc["paths"].items()) {
      for (auto& [verb, op] : ops.items()) {
        if (!op.is_object() || !op.contains("parameters") || !op.contains("tags") || op["tags"].empty()) continue;
        const auto* m = pool->FindMethodByName("uwb.v1.api." + op["tags"][0].get<std::string>() + "." +
                                               op.value("operationId", ""));
        if (m == nullptr) continue;
        for (Json& prm : op["parameters"]) {
          if (prm.value("in", "") == "body") continue;
          // A dotted parameter name: walk the request's fields.
          const Descriptor* d = m->input_type();
          const FieldDescriptor* f = nullptr;
          const std::string dotted = prm.value("name", "");
          std::string_view name = dotted;  // into `dotted`, which outlives the walk
          while (d != nullptr && !name.empty()) {
            const size_t dot = name.find('.');
            f = FieldOf(d, std::string(name.substr(0, dot)));
            if (f == nullptr || dot == std::string_view::npos) break;
            d = f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE ? f->message_type() : nullptr;
            name.remove_prefix(dot + 1);
            f = nullptr;
          }
          if (IsBoardIdField(f)) mark(prm);
        }
      }
    }
  }
  return doc.dump(2, ' ', false, Json::error_handler_t::replace);
}

}  // namespace uwb

#include "daemon/api/rest_binding.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "daemon/api/board_id.h"
#include "daemon/api/json_keys.h"
#include "google/api/annotations.pb.h"

namespace uwb {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;

const FieldDescriptor* FindField(const Descriptor* d, std::string_view name) { return FindFieldByAnyName(d, name); }

// Resolves a dotted path to (message, field), creating sub-messages on the way when msg is set.
Status Resolve(const Descriptor* d, std::string_view path, Message* msg, Message** owner,
               const FieldDescriptor** field) {
  for (;;) {
    const size_t dot = path.find('.');
    const std::string_view part = path.substr(0, dot);
    const FieldDescriptor* f = FindField(d, part);
    if (f == nullptr) {
      return Status(StatusCode::kInvalidArgument, "unknown field '" + std::string(part) + "' in " + d->full_name());
    }
    if (dot == std::string_view::npos) {
      *field = f;
      if (owner) *owner = msg;
      return Status::Ok();
    }
    if (f->type() != FieldDescriptor::TYPE_MESSAGE || f->is_repeated()) {
      return Status(StatusCode::kInvalidArgument, "field '" + std::string(part) + "' has no sub-fields");
    }
    if (msg != nullptr) msg = msg->GetReflection()->MutableMessage(msg, f);
    d = f->message_type();
    path.remove_prefix(dot + 1);
  }
}

// The fields along a dotted path (proto or JSON names); false when a part is unknown or has no
// sub-fields.
bool ResolveChain(const Descriptor* d, std::string_view path, std::vector<const FieldDescriptor*>* chain) {
  chain->clear();
  for (;;) {
    const size_t dot = path.find('.');
    const FieldDescriptor* f = FindField(d, path.substr(0, dot));
    if (f == nullptr) return false;
    chain->push_back(f);
    if (dot == std::string_view::npos) return true;
    if (f->type() != FieldDescriptor::TYPE_MESSAGE || f->is_repeated()) return false;
    d = f->message_type();
    path.remove_prefix(dot + 1);
  }
}

// One chain is a prefix of the other: setting one touches the other.
bool Overlap(const std::vector<const FieldDescriptor*>& a, const std::vector<const FieldDescriptor*>& b) {
  const size_t n = std::min(a.size(), b.size());
  return std::equal(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(n), b.begin());
}

template <typename T>
bool ParseInt(std::string_view s, T* out) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  auto r = std::from_chars(b, e, *out);
  return r.ec == std::errc() && r.ptr == e;
}

bool ParseDouble(std::string_view s, double* out) {
  if (s.empty()) return false;
  const std::string tmp(s);
  char* end = nullptr;
  *out = std::strtod(tmp.c_str(), &end);
  return end == tmp.c_str() + tmp.size() && std::isfinite(*out);
}

bool IsWrapper(const Descriptor* d) {
  const std::string& n = d->full_name();
  return n.rfind("google.protobuf.", 0) == 0 && n.size() > 5 && n.compare(n.size() - 5, 5, "Value") == 0 &&
         d->FindFieldByName("value") != nullptr;
}

}  // namespace

const google::protobuf::FieldDescriptor* FindFieldByAnyName(const google::protobuf::Descriptor* d,
                                                           std::string_view name) {
  if (const FieldDescriptor* f = d->FindFieldByName(std::string(name))) return f;
  for (int i = 0; i < d->field_count(); ++i) {
    if (d->field(i)->json_name() == name) return d->field(i);
  }
  return nullptr;
}

std::string RestRoute::RouterPattern() const {
  std::string out;
  int n = 0;
  for (size_t i = 0; i < segments.size(); ++i) {
    out += '/';
    if (segments[i].field.empty()) {
      out += segments[i].literal;
      if (i + 1 == segments.size() && !custom_verb.empty()) out += ":" + custom_verb;
    } else {
      out += "{p" + std::to_string(n++) + "}";
    }
  }
  return out;
}

std::optional<std::vector<std::pair<std::string, std::string>>> RestRoute::Match(std::string_view path) const {
  std::vector<std::string_view> parts;
  if (path.empty() || path.front() != '/') return std::nullopt;
  size_t i = 1;
  while (i <= path.size()) {
    size_t j = path.find('/', i);
    if (j == std::string_view::npos) j = path.size();
    parts.push_back(path.substr(i, j - i));
    i = j + 1;
  }
  if (parts.size() != segments.size()) return std::nullopt;
  std::vector<std::pair<std::string, std::string>> out;
  for (size_t k = 0; k < parts.size(); ++k) {
    std::string_view p = parts[k];
    const bool last = k + 1 == parts.size();
    if (last && !custom_verb.empty()) {
      const std::string suffix = ":" + custom_verb;
      if (p.size() <= suffix.size() || p.substr(p.size() - suffix.size()) != suffix) return std::nullopt;
      p.remove_suffix(suffix.size());
    } else if (last && !segments[k].field.empty() && p.find(':') != std::string_view::npos) {
      return std::nullopt;  // "{id}:verb" of another rule
    }
    if (segments[k].field.empty()) {
      if (p != segments[k].literal) return std::nullopt;
      continue;
    }
    std::string value;
    if (p.empty() || !PercentDecode(p, &value)) return std::nullopt;
    out.emplace_back(segments[k].field, std::move(value));
  }
  return out;
}

namespace {

Status ParseTemplate(const std::string& tmpl, RestRoute* r) {
  if (tmpl.empty() || tmpl.front() != '/') {
    return Status(StatusCode::kInvalidArgument, "template '" + tmpl + "' does not start with '/'");
  }
  std::string_view rest(tmpl);
  // A ":verb" after the last '/' that is outside braces.
  const size_t last_slash = rest.rfind('/');
  const size_t colon = rest.find(':', last_slash);
  const size_t brace = rest.find('}', last_slash);
  if (colon != std::string_view::npos && (brace == std::string_view::npos || colon > brace)) {
    r->custom_verb = std::string(rest.substr(colon + 1));
    rest = rest.substr(0, colon);
  }
  size_t i = 1;
  while (i <= rest.size()) {
    size_t j = rest.find('/', i);
    if (j == std::string_view::npos) j = rest.size();
    const std::string_view seg = rest.substr(i, j - i);
    RestRoute::Segment s;
    if (seg.size() > 2 && seg.front() == '{' && seg.back() == '}') {
      s.field = std::string(seg.substr(1, seg.size() - 2));
      if (s.field.find('=') != std::string::npos) {
        return Status(StatusCode::kInvalidArgument, "template '" + tmpl + "': {field=pattern} is not supported");
      }
    } else if (seg.empty() || seg.find_first_of("{}*") != std::string_view::npos) {
      return Status(StatusCode::kInvalidArgument,
                    "template '" + tmpl + "': unsupported segment '" + std::string(seg) + "'");
    } else {
      s.literal = std::string(seg);
    }
    r->segments.push_back(std::move(s));
    i = j + 1;
  }
  return Status::Ok();
}

Status AddRule(const google::protobuf::MethodDescriptor* m, const google::api::HttpRule& rule,
               std::vector<RestRoute>* out) {
  RestRoute r;
  r.method = m;
  r.grpc_path = "/" + m->service()->full_name() + "/" + m->name();
  r.streaming = m->server_streaming();
  r.body = rule.body();
  std::string tmpl;
  switch (rule.pattern_case()) {
    case google::api::HttpRule::kGet: r.verb = HttpVerb::get; tmpl = rule.get(); break;
    case google::api::HttpRule::kPost: r.verb = HttpVerb::post; tmpl = rule.post(); break;
    case google::api::HttpRule::kPut: r.verb = HttpVerb::put; tmpl = rule.put(); break;
    case google::api::HttpRule::kPatch: r.verb = HttpVerb::patch; tmpl = rule.patch(); break;
    case google::api::HttpRule::kDelete: r.verb = HttpVerb::delete_; tmpl = rule.delete_(); break;
    default:
      return Status(StatusCode::kInvalidArgument, m->full_name() + ": custom http patterns are not supported");
  }
  r.pattern = tmpl;
  if (Status t = ParseTemplate(tmpl, &r); !t.ok()) {
    return Status(t.code(), m->full_name() + ": " + t.message());
  }
  for (const auto& s : r.segments) {
    const FieldDescriptor* f = nullptr;
    if (s.field.empty()) continue;
    if (Status resolved = Resolve(m->input_type(), s.field, nullptr, nullptr, &f); !resolved.ok()) {
      return Status(resolved.code(), m->full_name() + ": " + resolved.message());
    }
  }
  if (!r.body.empty() && r.body != "*") {
    const FieldDescriptor* f = m->input_type()->FindFieldByName(r.body);
    if (f == nullptr || f->type() != FieldDescriptor::TYPE_MESSAGE || f->is_repeated()) {
      return Status(StatusCode::kInvalidArgument,
                    m->full_name() + ": body field '" + r.body + "' is not a message field of the request");
    }
  }
  if (r.streaming && (r.verb != HttpVerb::get || m->client_streaming())) {
    return Status(StatusCode::kInvalidArgument,
                  m->full_name() + ": only server-streaming GET rules are supported (as WebSocket)");
  }
  out->push_back(std::move(r));
  return Status::Ok();
}

}  // namespace

Status ParseRoutes(const google::protobuf::MethodDescriptor* method, std::vector<RestRoute>* out) {
  if (!method->options().HasExtension(google::api::http)) return Status::Ok();
  const google::api::HttpRule& rule = method->options().GetExtension(google::api::http);
  if (Status added = AddRule(method, rule, out); !added.ok()) return added;
  for (const auto& extra : rule.additional_bindings()) {
    if (Status added = AddRule(method, extra, out); !added.ok()) return added;
  }
  return Status::Ok();
}

bool PercentDecode(std::string_view in, std::string* out) {
  out->clear();
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i] != '%') {
      out->push_back(in[i]);
      continue;
    }
    if (i + 2 >= in.size()) return false;
    unsigned v = 0;
    auto r = std::from_chars(in.data() + i + 1, in.data() + i + 3, v, 16);
    if (r.ec != std::errc() || r.ptr != in.data() + i + 3) return false;
    out->push_back(static_cast<char>(v));
    i += 2;
  }
  return true;
}

Status SetFieldFromText(Message* msg, std::string_view field_path, std::string_view text) {
  Message* owner = nullptr;
  const FieldDescriptor* f = nullptr;
  if (Status resolved = Resolve(msg->GetDescriptor(), field_path, msg, &owner, &f); !resolved.ok()) return resolved;
  const std::string name(field_path);
  if (IsBoardIdField(f)) {  // uint64, repeated uint64 or UInt64Value: hex or decimal
    uint64_t v = 0;
    if (!ParseBoardId(text, &v)) {
      const std::string shown = text.size() > 64 ? std::string(text.substr(0, 64)) + "..." : std::string(text);
      return Status(StatusCode::kInvalidArgument, "field '" + name + "': '" + shown + "' is not " + kBoardIdForms);
    }
    const Reflection* r = owner->GetReflection();
    if (f->type() == FieldDescriptor::TYPE_MESSAGE) {
      Message* w = r->MutableMessage(owner, f);
      w->GetReflection()->SetUInt64(w, w->GetDescriptor()->FindFieldByName("value"), v);
    } else {
      f->is_repeated() ? r->AddUInt64(owner, f, v) : r->SetUInt64(owner, f, v);
    }
    return Status::Ok();
  }
  if (f->type() == FieldDescriptor::TYPE_MESSAGE) {
    if (f->is_repeated() || !IsWrapper(f->message_type())) {
      return Status(StatusCode::kInvalidArgument, "field '" + name + "' cannot be set from a path or query parameter");
    }
    Message* w = owner->GetReflection()->MutableMessage(owner, f);
    if (Status set = SetFieldFromText(w, "value", text); !set.ok()) {
      return Status(set.code(), "field '" + name + "': " + set.message());
    }
    return Status::Ok();
  }
  const Reflection* refl = owner->GetReflection();
  const bool rep = f->is_repeated();
  auto bad = [&](const char* what) {
    const std::string shown = text.size() > 64 ? std::string(text.substr(0, 64)) + "..." : std::string(text);
    return Status(StatusCode::kInvalidArgument, "field '" + name + "': '" + shown + "' is not " + what);
  };
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_STRING:
      if (f->type() == FieldDescriptor::TYPE_BYTES) return bad("settable from text (bytes)");
      if (!IsValidUtf8(text)) {
        return Status(StatusCode::kInvalidArgument, "field '" + name + "': the value is not valid UTF-8");
      }
      rep ? refl->AddString(owner, f, std::string(text)) : refl->SetString(owner, f, std::string(text));
      return Status::Ok();
    case FieldDescriptor::CPPTYPE_INT32: {
      int32_t v;
      if (!ParseInt(text, &v)) return bad("a 32-bit integer");
      rep ? refl->AddInt32(owner, f, v) : refl->SetInt32(owner, f, v);
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_INT64: {
      int64_t v;
      if (!ParseInt(text, &v)) return bad("a 64-bit integer");
      rep ? refl->AddInt64(owner, f, v) : refl->SetInt64(owner, f, v);
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_UINT32: {
      uint32_t v;
      if (!ParseInt(text, &v)) return bad("an unsigned 32-bit integer");
      rep ? refl->AddUInt32(owner, f, v) : refl->SetUInt32(owner, f, v);
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_UINT64: {
      uint64_t v;
      if (!ParseInt(text, &v)) return bad("an unsigned 64-bit integer");
      rep ? refl->AddUInt64(owner, f, v) : refl->SetUInt64(owner, f, v);
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_DOUBLE:
    case FieldDescriptor::CPPTYPE_FLOAT: {
      double v;
      if (!ParseDouble(text, &v)) return bad("a finite number");
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) {
        rep ? refl->AddDouble(owner, f, v) : refl->SetDouble(owner, f, v);
      } else {
        rep ? refl->AddFloat(owner, f, static_cast<float>(v)) : refl->SetFloat(owner, f, static_cast<float>(v));
      }
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_BOOL: {
      bool v;
      if (text == "true" || text == "1") v = true;
      else if (text == "false" || text == "0") v = false;
      else return bad("true or false");
      rep ? refl->AddBool(owner, f, v) : refl->SetBool(owner, f, v);
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_ENUM: {
      const auto* e = f->enum_type()->FindValueByName(std::string(text));
      int32_t n;
      if (e == nullptr && ParseInt(text, &n)) e = f->enum_type()->FindValueByNumber(n);
      if (e == nullptr) return bad(("a value of " + f->enum_type()->full_name()).c_str());
      rep ? refl->AddEnum(owner, f, e) : refl->SetEnum(owner, f, e);
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_MESSAGE: break;
  }
  return bad("supported");
}

Status BindRequest(const RestRoute& route, const std::vector<std::pair<std::string, std::string>>& path_bindings,
                   std::string_view query, std::string_view body, Message* msg,
                   const std::vector<std::string>& skip_query) {
  // Body first, so that path values win over body members of the same name.
  const bool has_body = body.find_first_not_of(" \t\r\n") != std::string_view::npos;
  if (route.body.empty()) {
    if (has_body) {
      return Status(StatusCode::kInvalidArgument, "this route takes no request body");
    }
  } else if (has_body) {
    if (!IsValidUtf8(body)) {
      return Status(StatusCode::kInvalidArgument, "request body: not valid UTF-8 (JSON text must be UTF-8)");
    }
    std::string dup;
    const Descriptor* body_type = msg->GetDescriptor();
    if (route.body != "*") body_type = body_type->FindFieldByName(route.body)->message_type();
    if (FindDuplicateJsonKey(body, &dup, body_type)) {
      return Status(StatusCode::kInvalidArgument, "request body: duplicate JSON key '" + dup + "'");
    }
    Message* target = msg;
    if (route.body != "*") {
      const FieldDescriptor* f = msg->GetDescriptor()->FindFieldByName(route.body);
      target = msg->GetReflection()->MutableMessage(msg, f);
    }
    // Board ids in hex -> decimal, which the protobuf parser takes.
    const Result<std::string> decimal = BoardIdsToDecimal(body, target->GetDescriptor());
    if (!decimal.ok()) {
      return Status(StatusCode::kInvalidArgument, "request body: " + std::string(decimal.status().message()));
    }
    const std::string& decimal_ids = decimal.value();
    google::protobuf::util::JsonParseOptions opts;
    opts.ignore_unknown_fields = false;
    const auto st = google::protobuf::util::JsonStringToMessage(decimal_ids, target, opts);
    if (!st.ok()) {
      return Status(StatusCode::kInvalidArgument, "request body: " + std::string(st.message()));
    }
  }
  const Descriptor* d = msg->GetDescriptor();
  std::vector<std::vector<const FieldDescriptor*>> path_chains;
  for (const auto& [field, value] : path_bindings) {
    if (Status set = SetFieldFromText(msg, field, value); !set.ok()) return set;
    path_chains.emplace_back();
    ResolveChain(d, field, &path_chains.back());  // resolvable: SetFieldFromText succeeded
  }
  if (query.empty()) return Status::Ok();
  if (route.body == "*") {
    return Status(StatusCode::kInvalidArgument, "this route takes its parameters in the body, not the query string");
  }
  std::vector<const FieldDescriptor*> body_chain;
  if (!route.body.empty()) body_chain.push_back(d->FindFieldByName(route.body));
  std::vector<std::vector<const FieldDescriptor*>> seen;  // fields the query set so far
  std::vector<const FieldDescriptor*> chain;
  size_t i = 0;
  while (i <= query.size()) {
    size_t j = query.find('&', i);
    if (j == std::string_view::npos) j = query.size();
    const std::string_view kv = query.substr(i, j - i);
    i = j + 1;
    if (kv.empty()) continue;
    const size_t eq = kv.find('=');
    std::string key, value;
    if (!PercentDecode(kv.substr(0, eq), &key) ||
        !PercentDecode(eq == std::string_view::npos ? std::string_view() : kv.substr(eq + 1), &value)) {
      return Status(StatusCode::kInvalidArgument, "query: malformed percent-encoding");
    }
    bool skip = false;
    for (const auto& s : skip_query) skip = skip || s == key;
    if (skip) continue;
    if (ResolveChain(d, key, &chain)) {
      if (!body_chain.empty() && Overlap(chain, body_chain)) {
        return Status(StatusCode::kInvalidArgument, "query parameter '" + key + "' belongs in the body");
      }
      for (const auto& p : path_chains) {
        if (Overlap(chain, p)) {
          return Status(StatusCode::kInvalidArgument, "query parameter '" + key +
                                                          "' names a field the path already binds ('" +
                                                          p.back()->name() + "'); it cannot be given in the query");
        }
      }
      for (const auto& s : seen) {
        if (Overlap(chain, s) && !(chain == s && chain.back()->is_repeated())) {
          return Status(StatusCode::kInvalidArgument, "query parameter '" + key + "' is given more than once");
        }
      }
      seen.push_back(chain);
    }
    if (Status set = SetFieldFromText(msg, key, value); !set.ok()) {
      return Status(set.code(), "query parameter '" + key + "': " + set.message());
    }
  }
  return Status::Ok();
}

std::string MessageToRestJson(const Message& msg) { return ApiMessageToJson(msg); }

}  // namespace uwb

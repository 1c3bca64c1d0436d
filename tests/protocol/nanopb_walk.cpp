#include "tests/protocol/nanopb_walk.h"

#include <cstring>
#include <vector>

#include <pb_common.h>

namespace uwb::golden {
namespace {

std::string Join(const std::string& prefix, unsigned tag) {
  return prefix.empty() ? std::to_string(tag) : prefix + "." + std::to_string(tag);
}

std::string CompareValue(const pb_field_iter_t& f, const void* a, const void* b,
                         const std::string& path);

std::string CompareMessage(const pb_msgdesc_t* desc, const void* a, const void* b,
                           const std::string& path) {
  pb_field_iter_t fa, fb;
  if (!pb_field_iter_begin_const(&fa, desc, a) || !pb_field_iter_begin_const(&fb, desc, b)) {
    return "";  // message without fields
  }
  do {
    const std::string p = Join(path, fa.tag);
    const pb_type_t htype = PB_HTYPE(fa.type);
    if (PB_ATYPE(fa.type) != PB_ATYPE_STATIC) return p + " (not static)";
    if (htype == PB_HTYPE_REPEATED) {
      const pb_size_t na = *static_cast<const pb_size_t*>(fa.pSize);
      const pb_size_t nb = *static_cast<const pb_size_t*>(fb.pSize);
      if (na != nb) return p + " (count " + std::to_string(na) + " vs " + std::to_string(nb) + ")";
      for (pb_size_t i = 0; i < na; ++i) {
        const auto* ea = static_cast<const char*>(fa.pData) + i * fa.data_size;
        const auto* eb = static_cast<const char*>(fb.pData) + i * fb.data_size;
        std::string d = CompareValue(fa, ea, eb, p + "[" + std::to_string(i) + "]");
        if (!d.empty()) return d;
      }
      continue;
    }
    if (htype == PB_HTYPE_ONEOF) {
      const pb_size_t wa = *static_cast<const pb_size_t*>(fa.pSize);
      const pb_size_t wb = *static_cast<const pb_size_t*>(fb.pSize);
      if (wa != wb) return p + " (oneof selects " + std::to_string(wa) + " vs " + std::to_string(wb) + ")";
      if (wa != fa.tag) continue;  // another member of the oneof is the active one
    } else if (htype == PB_HTYPE_OPTIONAL && fa.pSize != nullptr) {
      const bool ha = *static_cast<const bool*>(fa.pSize);
      const bool hb = *static_cast<const bool*>(fb.pSize);
      if (ha != hb) return p + " (presence)";
      if (!ha) continue;
    }
    std::string d = CompareValue(fa, fa.pData, fb.pData, p);
    if (!d.empty()) return d;
  } while (pb_field_iter_next(&fa) && pb_field_iter_next(&fb));
  return "";
}

std::string CompareValue(const pb_field_iter_t& f, const void* a, const void* b,
                         const std::string& path) {
  switch (PB_LTYPE(f.type)) {
    case PB_LTYPE_SUBMESSAGE:
    case PB_LTYPE_SUBMSG_W_CB:
      return CompareMessage(f.submsg_desc, a, b, path);
    case PB_LTYPE_STRING:
      return std::strncmp(static_cast<const char*>(a), static_cast<const char*>(b), f.data_size) == 0
                 ? ""
                 : path + " (string)";
    case PB_LTYPE_BYTES: {
      const auto* ba = static_cast<const pb_bytes_array_t*>(a);
      const auto* bb = static_cast<const pb_bytes_array_t*>(b);
      if (ba->size != bb->size) return path + " (bytes size)";
      return std::memcmp(ba->bytes, bb->bytes, ba->size) == 0 ? "" : path + " (bytes)";
    }
    default:  // bool, varints, fixed32/64 (floats bit for bit), fixed-length bytes
      return std::memcmp(a, b, f.data_size) == 0 ? "" : path + " (value)";
  }
}

std::string FindCallbackIn(const pb_msgdesc_t* desc, const std::string& path, int depth) {
  if (depth > 16) return "";  // recursive message types: the first levels are enough
  // The iterator needs a message pointer; its field pointers are never dereferenced here.
  alignas(8) static char dummy[1 << 16];
  pb_field_iter_t f;
  if (!pb_field_iter_begin(&f, desc, dummy)) return "";
  do {
    const std::string p = Join(path, f.tag);
    if (PB_ATYPE(f.type) == PB_ATYPE_CALLBACK) return p;
    if (PB_LTYPE_IS_SUBMSG(f.type) && f.submsg_desc != nullptr) {
      std::string d = FindCallbackIn(f.submsg_desc, p, depth + 1);
      if (!d.empty()) return d;
    }
  } while (pb_field_iter_next(&f));
  return "";
}

}  // namespace

std::string CompareNanopb(const pb_msgdesc_t* desc, const void* a, const void* b) {
  return CompareMessage(desc, a, b, "");
}

std::string FindCallbackField(const pb_msgdesc_t* desc) { return FindCallbackIn(desc, "", 0); }

}  // namespace uwb::golden

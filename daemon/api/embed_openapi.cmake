# cmake -DIN=<swagger.json> -DOUT=<file.cpp> -P embed_openapi.cmake
# Writes a C++ file defining uwb::kOpenApiJson with the contents of IN (build-time embedding).
file(READ ${IN} _json)
string(LENGTH "${_json}" _len)
set(_chunks "")
set(_pos 0)
# String literals in pieces of 4000 characters (portable literal length), concatenated.
while(_pos LESS _len)
  string(SUBSTRING "${_json}" ${_pos} 4000 _piece)
  string(APPEND _chunks "R\"uwbopenapi(${_piece})uwbopenapi\"\n")
  math(EXPR _pos "${_pos} + 4000")
endwhile()
file(WRITE ${OUT}.tmp "// Generated from ${IN}; do not edit.\n#include \"daemon/api/api_component.h\"\nnamespace uwb {\nconst char* const kOpenApiJson =\n${_chunks};\n}  // namespace uwb\n")
file(COPY_FILE ${OUT}.tmp ${OUT} ONLY_IF_DIFFERENT)

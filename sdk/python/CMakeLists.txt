# sdk/python: the uwb_client Python package. At build time protoc + grpc_python_plugin generate the
# stubs of the API protos (and google/api) into ${CMAKE_CURRENT_BINARY_DIR}, where the package's
# sources are copied too: PYTHONPATH=<build>/sdk/python python3 -c "import uwb_client".
find_program(UWB_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(NOT UWB_GRPC_PYTHON_PLUGIN)
  message(STATUS "grpc_python_plugin not found: no Python SDK")
  return()
endif()
set(_out ${CMAKE_CURRENT_BINARY_DIR})
set(_gen "")
foreach(p ${UWB_API_PROTOS})
  string(REGEX REPLACE "\\.proto$" "" _stem ${p})
  list(APPEND _gen ${_out}/${_stem}_pb2.py ${_out}/${_stem}_pb2_grpc.py)
endforeach()
list(APPEND _gen ${_out}/google/api/annotations_pb2.py ${_out}/google/api/http_pb2.py)
set(_deps "")
foreach(p ${UWB_API_PROTOS})
  list(APPEND _deps ${UWB_PROTO_ROOT}/${p})
endforeach()
add_custom_command(
  OUTPUT ${_gen}
  COMMAND protobuf::protoc -I${UWB_PROTO_ROOT} -I${UWB_GOOGLEAPIS_DIR} --python_out=${_out}
          --grpc_python_out=${_out} --plugin=protoc-gen-grpc_python=${UWB_GRPC_PYTHON_PLUGIN} ${UWB_API_PROTOS}
  COMMAND protobuf::protoc -I${UWB_GOOGLEAPIS_DIR} --python_out=${_out} google/api/annotations.proto google/api/http.proto
  WORKING_DIRECTORY ${UWB_PROTO_ROOT}
  DEPENDS ${_deps}
  COMMENT "protoc: Python API stubs"
  VERBATIM)
set(_py uwb_client/__init__.py uwb_client/client.py)
set(_copied "")
foreach(f ${_py})
  add_custom_command(OUTPUT ${_out}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${_out}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${f} VERBATIM)
  list(APPEND _copied ${_out}/${f})
endforeach()
add_custom_target(uwb_client_python ALL DEPENDS ${_gen} ${_copied})
set(UWB_PYTHON_SDK_DIR ${_out} CACHE INTERNAL "PYTHONPATH of the Python SDK")
# Installed (component python, in the Debian package) as plain modules of Debian's python3:
# <prefix>/lib/python3/dist-packages/{uwb_client, uwb/v1, google/api}. uwb/ and google/ are namespace
# packages (no __init__.py; google/ is shared with python3-protobuf's google/protobuf).
set(UWB_PYTHON_INSTALL_DIR lib/python3/dist-packages)
install(DIRECTORY ${_out}/uwb_client ${_out}/uwb DESTINATION ${UWB_PYTHON_INSTALL_DIR} COMPONENT python
  FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)
install(DIRECTORY ${_out}/google/api DESTINATION ${UWB_PYTHON_INSTALL_DIR}/google COMPONENT python
  FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)

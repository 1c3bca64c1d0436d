"""uwb_client: Python client of uwbd's public API (proto/uwb/v1, package uwb.v1.api).

Stubs are generated at build time (protoc + grpc_python_plugin) next to this package in the build
tree (<build>/sdk/python); put that directory on PYTHONPATH. Works with Debian's python3-grpcio and
python3-protobuf.
"""
from .client import Client, read_token  # noqa: F401

__all__ = ["Client", "read_token"]

"""A thin Pythonic layer over the generated gRPC stubs: survey management and live positions."""
import os
import time

import grpc

from uwb.v1 import anchors_pb2, anchors_pb2_grpc
from uwb.v1 import common_pb2
from uwb.v1 import devices_pb2, devices_pb2_grpc
from uwb.v1 import positions_pb2, positions_pb2_grpc
from uwb.v1 import config_pb2_grpc
from uwb.v1 import tokens_pb2_grpc

_NO_RETRY = (grpc.StatusCode.UNAUTHENTICATED, grpc.StatusCode.PERMISSION_DENIED,
             grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.UNIMPLEMENTED)


def read_token(token=None, state_dir="./uwbd-state"):
    """The token: `token`, else $UWB_TOKEN, else <state_dir>/admin.token; None if none."""
    if token:
        return token
    if os.environ.get("UWB_TOKEN"):
        return os.environ["UWB_TOKEN"]
    try:
        with open(os.path.join(state_dir, "admin.token")) as f:
            return f.readline().strip() or None
    except OSError:
        return None


class Client:
    """Connection to uwbd's gRPC port. Failed calls raise grpc.RpcError with the server's code."""

    def __init__(self, target="127.0.0.1:50051", token=None, tls=False, ca_file=None,
                 state_dir="./uwbd-state", timeout=5.0):
        self.token = read_token(token, state_dir)
        self.timeout = timeout
        if tls or ca_file:
            roots = open(ca_file, "rb").read() if ca_file else None
            self.channel = grpc.secure_channel(target, grpc.ssl_channel_credentials(roots))
        else:
            self.channel = grpc.insecure_channel(target)
        self.anchors_stub = anchors_pb2_grpc.AnchorsServiceStub(self.channel)
        self.devices_stub = devices_pb2_grpc.DevicesServiceStub(self.channel)
        self.positions_stub = positions_pb2_grpc.PositionsServiceStub(self.channel)
        self.config_stub = config_pb2_grpc.ConfigServiceStub(self.channel)
        self.tokens_stub = tokens_pb2_grpc.TokensServiceStub(self.channel)

    def close(self):
        self.channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _md(self):
        return [("authorization", "Bearer " + self.token)] if self.token else []

    def _call(self, method, request):
        return method(request, metadata=self._md(), timeout=self.timeout)

    # ---- survey
    def anchors(self):
        """Every anchor (uwb.v1.api.Anchor messages), ordered by id."""
        return list(self._call(self.anchors_stub.ListAnchors, anchors_pb2.ListAnchorsRequest()).anchors)

    def add_anchor(self, anchor_id, x_m, y_m, z_m, antenna_delay_ticks=0, device_id=0, notes="", method=""):
        a = anchors_pb2.Anchor(id=anchor_id, x_m=x_m, y_m=y_m, z_m=z_m, antenna_delay_ticks=antenna_delay_ticks,
                               device_id=device_id, notes=notes, method=method)
        return self._call(self.anchors_stub.CreateAnchor, anchors_pb2.CreateAnchorRequest(anchor=a)).anchor

    def update_anchor(self, anchor_id, expected_version=0, **fields):
        """Changes only the given fields, e.g. update_anchor("A1", x_m=1.25, notes="moved")."""
        req = anchors_pb2.UpdateAnchorRequest(id=anchor_id, expected_version=expected_version)
        for name, value in fields.items():
            getattr(req, name).value = value  # wrapper fields
        return self._call(self.anchors_stub.UpdateAnchor, req).anchor

    def delete_anchor(self, anchor_id, expected_version=0):
        self._call(self.anchors_stub.DeleteAnchor,
                   anchors_pb2.DeleteAnchorRequest(id=anchor_id, expected_version=expected_version))

    def import_csv(self, text):
        """Adds the anchors of a survey CSV not yet present; returns (added, kept_existing)."""
        r = self._call(self.anchors_stub.ImportAnchors, anchors_pb2.ImportAnchorsRequest(csv=text))
        return list(r.added), list(r.kept_existing)

    def export_csv(self):
        return self._call(self.anchors_stub.ExportAnchors, anchors_pb2.ExportAnchorsRequest()).csv

    # ---- devices
    def devices(self):
        return list(self._call(self.devices_stub.ListDevices, devices_pb2.ListDevicesRequest()).devices)

    def approve(self, device_id, role=None):
        roles = {None: common_pb2.ROLE_UNSPECIFIED, "tag": common_pb2.ROLE_TAG, "anchor": common_pb2.ROLE_ANCHOR}
        return self._call(self.devices_stub.ApproveDevice,
                          devices_pb2.ApproveDeviceRequest(id=device_id, role=roles[role])).device

    def reject(self, device_id):
        return self._call(self.devices_stub.RejectDevice, devices_pb2.RejectDeviceRequest(id=device_id)).device

    # ---- positions
    def latest_positions(self):
        return list(self._call(self.positions_stub.GetLatestPositions,
                               positions_pb2.GetLatestPositionsRequest()).positions)

    def history(self, tag_id, start_ns=0, end_ns=0, limit=0):
        req = positions_pb2.ListPositionHistoryRequest(tag_id=tag_id, start_ns=start_ns, end_ns=end_ns, limit=limit)
        return list(self._call(self.positions_stub.ListPositionHistory, req).positions)

    def watch_positions(self, tag_ids=(), reconnect=True, max_backoff_s=5.0):
        """Yields live uwb.v1.api.PositionUpdate messages. With `reconnect` a dropped stream (daemon
        restart, network) is reopened with exponential backoff; authentication and argument errors
        are raised."""
        req = positions_pb2.WatchPositionsRequest(tag_ids=list(tag_ids))
        backoff = 0.2
        while True:
            try:
                for update in self.positions_stub.WatchPositions(req, metadata=self._md(), wait_for_ready=True):
                    backoff = 0.2
                    yield update
                if not reconnect:
                    return
            except grpc.RpcError as e:
                if not reconnect or e.code() in _NO_RETRY:
                    raise
            except ValueError:  # the channel was closed: the caller is done
                return
            time.sleep(backoff)
            backoff = min(backoff * 2, max_backoff_s)

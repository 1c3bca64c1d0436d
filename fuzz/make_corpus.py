#!/usr/bin/env python3
"""Writes the seed corpora fuzz/corpus/<target>/ from the golden vectors (tests/protocol/golden), the
sample data (data/samples), the simulator scenarios and the test fixtures. Run from anywhere:
    python3 fuzz/make_corpus.py
The files are committed; rerun only when the sources change (the output is deterministic).
Crash reproducers found by fuzzing are kept next to the seeds as crash-<what> and are not rewritten."""
import os
import pathlib
import struct

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "fuzz" / "corpus"
GOLDEN = ROOT / "tests" / "protocol" / "golden"


def write(target, name, data):
    d = OUT / target
    d.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    (d / name).write_bytes(data)


def hexfile(path):
    lines = [l.strip() for l in path.read_text().splitlines() if l.strip() and not l.startswith("#")]
    return bytes.fromhex("".join(lines))


def keyvalues(path):
    out = {}
    for l in path.read_text().splitlines():
        if l.startswith("#") or "=" not in l:
            continue
        k, v = l.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def header(flags, device_id, counter, version=2):
    return b"UW" + bytes([version, flags]) + struct.pack("<QQ", device_id, counter)


def clean(target):
    d = OUT / target
    if d.is_dir():
        for f in d.iterdir():
            if f.name.startswith("seed-"):
                f.unlink()


for t in ["frame_open", "uplink", "config_push", "ble_config", "rest_binding", "survey_csv", "range_log_csv",
          "scenario_toml", "static_files"]:
    clean(t)

# ---- frame_open: sealed golden datagrams, a Hello frame, and near misses ----
up = keyvalues(GOLDEN / "sealed_uplink.txt")
down = keyvalues(GOLDEN / "sealed_downlink.txt")
dev = int(up["device_id"], 16)
sealed_up = bytes.fromhex(up["datagram"])
write("frame_open", "seed-sealed-uplink", sealed_up)
write("frame_open", "seed-sealed-downlink", bytes.fromhex(down["datagram"]))
hello = hexfile(GOLDEN / "uplink_hello.hex")
write("frame_open", "seed-hello", header(0x04, dev, 1) + hello)
write("frame_open", "seed-hello-empty", header(0x04, dev, 1))
write("frame_open", "seed-unsealed-not-hello", header(0x00, dev, 2) + hello)
write("frame_open", "seed-bad-flags", header(0x05, dev, 3) + hello)
write("frame_open", "seed-wrong-device", header(0x01, dev + 1, 4) + sealed_up[20:])
write("frame_open", "seed-bad-version", header(0x01, dev, 4, version=1) + sealed_up[20:])
write("frame_open", "seed-challenge", header(0x06, dev, 0) + hexfile(GOLDEN / "downlink_challenge.hex"))
write("frame_open", "seed-truncated", sealed_up[:30])
write("frame_open", "seed-header-only", sealed_up[:20])

# ---- uplink / config_push: the golden protobuf payloads ----
for f in sorted(GOLDEN.glob("uplink_*.hex")):
    write("uplink", "seed-" + f.stem, hexfile(f))
for f in sorted(GOLDEN.glob("downlink_*.hex")):
    write("config_push", "seed-" + f.stem, hexfile(f))
# The ConfigPush inside downlink_config_push.hex (Downlink.items[0].config_push, field 1 then 2).
def read_varint(b, i):
    v = s = 0
    while True:
        c = b[i]
        i += 1
        v |= (c & 0x7F) << s
        s += 7
        if c < 0x80:
            return v, i
dl = hexfile(GOLDEN / "downlink_config_push.hex")
assert dl[0] == 0x0A
n, i = read_varint(dl, 1)
item = dl[i:i + n]
assert item[0] == 0x12
n, j = read_varint(item, 1)
write("config_push", "seed-config-push-record", item[j:j + n])

# ---- ble_config: byte 0 % 3 == 0 anchor table, == 1 gateway ----
def ble_anchor(aid, x, y, z, delay):
    return struct.pack("<HiiiH", aid, x, y, z, delay)
anchors = [(2, 810, 3630, 3010), (3, 810, 6380, 3010), (4, 6310, 7660, 2830), (5, 6720, 3650, 2640)]
table = bytes([len(anchors)]) + b"".join(ble_anchor(a, x, y, z, 16385) for a, x, y, z in anchors)
write("ble_config", "seed-anchor-table", b"\x00" + table)
write("ble_config", "seed-anchor-table-empty", b"\x00\x00")
write("ble_config", "seed-anchor-table-far", b"\x00\x01" + ble_anchor(7, 10_000_000, -10_000_000, 9_999_999, 1))
gw_key = bytes.fromhex(up["gateway_public_key"])
write("ble_config", "seed-gateway", b"\x01" + bytes([127, 0, 0, 1]) + struct.pack("<H", 7710) + gw_key)
write("ble_config", "seed-unknown-characteristic", b"\x05" + table)

# ---- rest_binding: "target\nbody" ----
rest = {
    "get-device": "/v1/devices/42",
    "get-device-hex": "/v1/devices/0x2a",
    "approve": '/v1/devices/42:approve\n{"role":"ROLE_TAG"}',
    "set-role": '/v1/devices/0x7:setRole\n{"role":"ROLE_ANCHOR"}',
    "identify": '/v1/devices/7:identify\n{"duration_ms":2000}',
    "anchor-patch": '/v1/anchors/A%201\n{"x_m": 1.25, "notes": "moved", "site_id": 0}',
    "anchor-create": '/v1/anchors\n{"anchor":{"id":"A1","x_m":0.81,"y_m":3.63,"z_m":3.01,"device_id":"5"}}',
    "anchor-import": '/v1/anchors:import\n{"csv":"id,x,y,z\\nA1,9,9,9\\nA2,0.81,0.3,2.5\\n"}',
    "anchor-history": "/v1/anchors/A1/history?limit=5",
    "history": "/v1/positions?tag_id=7&start_ns=100&source=POSITION_SOURCE_TAG&limit=5",
    "watch": "/v1/positions:watch?tag_ids=1&tag_ids=2&access_token=x",
    "latest": "/v1/positions/latest?tag_ids=3",
    "settings": '/v1/config/settings\n{"settings":{"filter":{"mode":"FILTER_MODE_3D"}}}',
    "revision": "/v1/config/revisions/3",
    "site-create": '/v1/sites\n{"site":{"name":"paper room","width_m":8,"height_m":10}}',
    "floorplan": '/v1/sites/1/floorplan\n{"mime":"image/png","image":"iVBORw0KGgo="}',
    "token": '/v1/tokens\n{"name":"ci","role":"TOKEN_ROLE_ADMIN"}',
    "token-delete": "/v1/tokens/abc%2Fdef",
    "bad-json": "/v1/anchors\n{not json",
    "bad-escape": "/v1/devices/4%2",
}
for name, text in rest.items():
    write("rest_binding", "seed-" + name, text)

# ---- survey_csv ----
survey = {
    "paper-room": (ROOT / "data/samples/paper-room/anchors.csv").read_text(),
    "full": "id,x,y,z,antenna_delay,device\nA1,0,0,2,,1\nA2,4,0,2,,2\nA3,4,4,2,16388,\n",
    "quoted-bom-crlf": '\ufeffid,"x",y,z\r\n"A,1",0,0,2\r\n\r\nA2,1e1,-0.5,2\r\n',
    "reordered": "device,z,y,x,id\n0x10,2,1,1,B1\n17,2,2,2,B2\n",
    "bad-number": "id,x,y,z\nA1,0,0,2\nA2,abc,0,2\n",
    "duplicate": "id,x,y,z\nA1,0,0,2\nA1,1,1,2\n",
    "bad-device": "id,x,y,z,device\nA1,0,0,2,0xZZ\n",
    "missing-column": "id,x,y\nA1,0,0\n",
}
for name, text in survey.items():
    write("survey_csv", "seed-" + name, text)

# ---- range_log_csv: byte 0 bit 0 = anchors file, bits 1-2 delimiter, bit 3 ignore unknown ----
ranges = (ROOT / "data/samples/paper-room/ranges.csv").read_text().splitlines(keepends=True)
write("range_log_csv", "seed-ranges", b"\x00" + "".join(ranges[:40]).encode())
write("range_log_csv", "seed-ranges-no-power", b"\x00" + b"t_ns,tag,anchor,range_m\n1,t,0x02,1.5\n1,t,0x03,2\n")
write("range_log_csv", "seed-ranges-semicolon",
      b"\x0a" + b"anchor;t_ns;tag;range_m;extra\n0x02;5;\"t;0\";1.25;x\n\n0x03;5;t0;\"2\"\"\";y\n")
write("range_log_csv", "seed-ranges-bad", b"\x00" + b"t_ns,tag,anchor,range_m\nabc,t,0x02,1\n1,t\n1,\"t,0x02,1\n")
write("range_log_csv", "seed-anchors", b"\x01" + (ROOT / "data/samples/paper-room/anchors.csv").read_bytes())
write("range_log_csv", "seed-anchors-bias", b"\x01" + b"id,x,y,z,range_bias_m\nA1,0,0,2.5,0.1\nA2,6,0,2.5,\n")

# ---- scenario_toml ----
for f in sorted((ROOT / "firmware/sim/scenarios").glob("*.toml")):
    write("scenario_toml", "seed-" + f.stem, f.read_bytes())
write("scenario_toml", "seed-gateway-paper-room-static", (ROOT / "tests/gateway/paper-room-static.toml").read_bytes())

# ---- static_files: byte 0 & 3 = GET, HEAD, POST, PUT; lines: target, If-None-Match, If-Modified-Since ----
static = {
    "index": b"\x00/",
    "index-explicit": b"\x00/index.html",
    "asset": b"\x00/assets/app-1234abcd.js?v=1",
    "head-css": b"\x01/assets/app.css",
    "etag": b"\x00/assets/app.css\n\"f-0\", W/\"x\", *",
    "since": b"\x00/img/plan.png\n\nSun, 06 Nov 1994 08:49:37 GMT",
    "dir-redirect": b"\x00/assets?x=1",
    "dir-index": b"\x00/assets/",
    "odd-name": b"\x00/a%20b%25.txt",
    "hidden": b"\x00/.hidden",
    "dotdot": b"\x00/%2e%2e/secret.txt",
    "dotdot-plain": b"\x00/assets/../../secret.txt",
    "leak": b"\x00/leak.txt",
    "leakdir": b"\x00/leakdir/x.txt",
    "rel-leak": b"\x00/rel-leak.txt",
    "alias": b"\x00/alias.css",
    "reserved": b"\x00/v1/anchors",
    "reserved-encoded": b"\x00/%761/anchors",
    "post": b"\x02/index.html",
    "nul": b"\x00/index.html%00.js",
}
for name, data in static.items():
    write("static_files", "seed-" + name, data)

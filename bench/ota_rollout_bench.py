#!/usr/bin/env python3
"""ota_rollout_bench.py: a firmware rollout to a simulated site in real time (issue 14, "Numbers").

Real processes over loopback: the built uwbd (a temporary state directory and settings file, enroll
= auto, the scenario's survey, a release key it trusts), one `uwbsim --gateway` running every board
in real time (a generated scenario of anchors and tags whose boards trust the same key, 0.1.0 on
flash), and `uwbctl` for `firmware keygen` / `sign` / `upload` and `rollout create`. The image
(--image-kib of seeded random payload, version 0.2.0) goes to every board in waves; the bench
measures:

  - the rollout's wall time, from `uwbctl rollout create` to COMPLETED (target <= --target-s);
  - each tag's position update rate (samples of its position history in uwbd, GET /v1/positions)
    over a baseline window before the rollout and over the seconds the tag itself was downloading
    (its offered .. ready events), min and median over tags and their ratio (target: the min ratio
    >= 0.95); also over the whole rollout (reboots included), for information;
  - boards bricked: a board whose rollout state is not SUCCEEDED, or that does not run 0.2.0 by its
    Hello (GET /v1/devices firmware_version), or that was not heard from after the rollout; a board
    whose rollout state disagrees with the version it runs is an untruthful report and counts too
    (target 0).

With --loss P (a list: every value is one run on a fresh site), the boards' datagrams go through a
UDP relay on loopback (this script with --relay) that drops each datagram with probability P in
each direction, seeded; it forwards every board on its own socket bound to the board's own 127/8
address, so uwbd still sees one source per board. The closing line says how much slower the lossy
runs were than the first. Exit 1 when a target is missed (the 0-loss run: all three; lossy runs:
the rollout completes and nothing is bricked), 2 for a usage or set-up error.

Progress goes to stderr, the table to stdout. Binaries from build/default/bin (--bin or BIN_DIR).
"""
import argparse
import json
import os
import random
import re
import selectors
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

NEW_VERSION = "0.2.0"
OLD_VERSION = "0.1.0"
HEADER_BYTES = 160  # docs/formats.md: the image header before the payload


def log(msg):
    print("ota_rollout_bench: " + msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# The lossy relay (run as a child: ota_rollout_bench.py --relay ...)

def run_relay(listen_port, upstream_port, loss, seed, stats_path):
    """Forwards datagrams between boards (any 127/8 source) and uwbd on 127.0.0.1:upstream_port,
    dropping each one with probability `loss` in each direction. One upstream socket per board,
    bound to the board's own address, so uwbd's per-source view is unchanged."""
    rng_up = random.Random(seed * 2 + 1)
    rng_down = random.Random(seed * 2 + 2)
    front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    front.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    front.bind(("127.0.0.1", listen_port))
    front.setblocking(False)
    sel = selectors.DefaultSelector()
    sel.register(front, selectors.EVENT_READ, None)
    boards = {}  # board address -> upstream socket
    stats = {"up_forwarded": 0, "up_dropped": 0, "down_forwarded": 0, "down_dropped": 0, "boards": 0}
    stop = [False]

    def on_term(*_):
        stop[0] = True
    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGINT, on_term)
    upstream = ("127.0.0.1", upstream_port)
    while not stop[0]:
        for key, _ in sel.select(timeout=0.2):
            s = key.fileobj
            for _ in range(64):
                try:
                    data, addr = s.recvfrom(65536)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break
                if key.data is None:  # from a board
                    up = boards.get(addr)
                    if up is None:
                        up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                        up.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
                        try:
                            up.bind((addr[0], 0))
                        except OSError:
                            up.bind(("127.0.0.1", 0))
                        up.connect(upstream)
                        up.setblocking(False)
                        boards[addr] = up
                        sel.register(up, selectors.EVENT_READ, addr)
                        stats["boards"] = len(boards)
                    if rng_up.random() < loss:
                        stats["up_dropped"] += 1
                        continue
                    try:
                        up.send(data)
                        stats["up_forwarded"] += 1
                    except OSError:
                        stats["up_dropped"] += 1
                else:  # from uwbd to board key.data
                    if rng_down.random() < loss:
                        stats["down_dropped"] += 1
                        continue
                    try:
                        front.sendto(data, key.data)
                        stats["down_forwarded"] += 1
                    except OSError:
                        stats["down_dropped"] += 1
    with open(stats_path, "w") as f:
        json.dump(stats, f)
    return 0


# ---------------------------------------------------------------------------------------------
# Helpers

def free_port(kind=socket.SOCK_STREAM):
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def write_scenario(path, anchors, tags, rate_hz, seed):
    """A 24 x 16 m open room: anchors round the walls at alternating heights (3-D geometry), tags
    random-walking at walking pace in the middle, ranging one-to-many at rate_hz."""
    size_x, size_y = 24.0, 16.0
    lines = ["# Generated by bench/ota_rollout_bench.py: %d anchors round the walls, %d tags walking." % (anchors, tags),
             "[site]", 'name = "ota-bench"', "size_m = [%.1f, %.1f, 3.5]" % (size_x, size_y), ""]
    perim = 2 * (size_x + size_y)
    for i in range(anchors):
        d = perim * (i + 0.5) / anchors
        if d < size_x:
            x, y = d, 0.3
        elif d < size_x + size_y:
            x, y = size_x - 0.3, d - size_x
        elif d < 2 * size_x + size_y:
            x, y = size_x - (d - size_x - size_y), size_y - 0.3
        else:
            x, y = 0.3, size_y - (d - 2 * size_x - size_y)
        z = 3.0 if i % 2 == 0 else 2.2
        lines += ["[[anchors]]", "id = %d" % (2 + i), "position = [%.2f, %.2f, %.2f]" % (x, y, z), ""]
    for j in range(tags):
        lines += ["[[tags]]", "id = %d" % (0x100 + j), 'motion = "random_walk"',
                  "box_min = [3.0, 3.0, 0.9]", "box_max = [%.1f, %.1f, 1.3]" % (size_x - 3, size_y - 3),
                  "speed_mps = 1.0", "seed = %d" % (5000 + j), ""]
    lines += ["[phy]", "channel = 5", "prf_mhz = 64", "preamble_length = 128", "preamble_code = 9", 'sfd = "dw8"',
              'data_rate = "6m8"', 'phr_rate = "standard"', "sts_length = 0", "",
              "[channel]", "range_noise_m = 0.03", "path_loss_exponent = 2.0", "power_bias = true", "",
              "[sim]", "seed = %d" % seed, "clock_ppm_spread = 10.0", "clock_drift_ppm_per_sqrt_s = 0.01",
              "antenna_delay_spread_ticks = 16.0", "",
              "[ranging]", 'method = "one-to-many"', "rate_hz = %.3f" % rate_hz, ""]
    with open(path, "w") as f:
        f.write("\n".join(lines))


class Site:
    """One uwbd + (relay) + uwbsim in a temporary directory."""

    def __init__(self, args, loss, dirpath):
        self.args = args
        self.loss = loss
        self.dir = dirpath
        self.procs = []
        self.http = free_port()
        self.grpc = free_port()
        self.udp = free_port(socket.SOCK_DGRAM)
        self.relay_port = free_port(socket.SOCK_DGRAM)
        self.token = ""
        self.sim = None
        self.relay = None
        self.uwbd = None

    def bin(self, name):
        return os.path.join(self.args.bin, name)

    def spawn(self, argv, logname):
        f = open(os.path.join(self.dir, logname), "w")
        p = subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT)
        self.procs.append(p)
        return p

    def uwbctl(self, *a, check=True):
        argv = [self.bin("uwbctl")] + list(a)
        r = subprocess.run(argv, capture_output=True, text=True)
        if check and r.returncode != 0:
            raise RuntimeError("%s: exit %d: %s%s" % (" ".join(argv), r.returncode, r.stdout, r.stderr))
        return r.stdout

    def api(self, *a):
        return self.uwbctl(*a, "--server", "127.0.0.1:%d" % self.grpc, "--state-dir", self.state, "--json")

    @property
    def state(self):
        return os.path.join(self.dir, "state")

    def get(self, path):
        req = urllib.request.Request("http://127.0.0.1:%d%s" % (self.http, path),
                                     headers={"Authorization": "Bearer " + self.token})
        try:
            with urllib.request.urlopen(req, timeout=10) as r:
                body = r.read().decode()
        except (urllib.error.URLError, OSError, ConnectionError):
            return None
        if path == "/metrics":
            return body
        try:
            return json.loads(body)
        except ValueError:
            return None

    def metric(self, name):
        text = self.get("/metrics") or ""
        total = 0.0
        found = False
        for line in text.splitlines():
            if line.startswith("#"):
                continue
            parts = line.split()
            if len(parts) >= 2 and (parts[0] == name or parts[0].startswith(name + "{")):
                total += float(parts[1])
                found = True
        return total if found else 0.0

    def start(self):
        a = self.args
        scenario = os.path.join(self.dir, "ota-bench.toml")
        tags = a.boards - a.anchors
        write_scenario(scenario, a.anchors, tags, a.tag_rate_hz, a.seed)
        self.scenario = scenario
        self.uwbctl("firmware", "keygen", "--out", os.path.join(self.dir, "release"))
        r = subprocess.run([self.bin("uwbsim"), "--scenario", scenario, "--write-survey",
                            os.path.join(self.dir, "survey.csv"), "--calibrated"], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError("uwbsim --write-survey: " + r.stderr)
        settings = os.path.join(self.dir, "uwbd.toml")
        with open(settings, "w") as f:
            f.write('state_dir = "%s"\n' % self.state)
            f.write("udp_port = %d\nhttp_port = %d\ngrpc_port = %d\n" % (self.udp, self.http, self.grpc))
            f.write('enroll = "auto"\nenroll_auto_per_minute = 100000\nenroll_auto_max_total = 100000\n')
            f.write('survey = "%s"\n' % os.path.join(self.dir, "survey.csv"))
            f.write('ota_release_keys = "%s"\n' % os.path.join(self.dir, "release.pub"))
            if a.board_rate:
                f.write("ota_board_rate_bytes_per_s = %d\n" % a.board_rate)
            if a.site_rate:
                f.write("ota_site_rate_bytes_per_s = %d\n" % a.site_rate)
            f.write('log_level = "info"\n')
        self.uwbd = self.spawn([self.bin("uwbd"), "--config", settings], "uwbd.log")
        deadline = time.time() + 15
        while time.time() < deadline:
            if os.path.exists(os.path.join(self.state, "admin.token")) and self.get("/healthz") is not None:
                break
            if self.uwbd.poll() is not None:
                break
            time.sleep(0.1)
        if self.get("/healthz") is None:
            raise RuntimeError("uwbd did not start:\n" + open(os.path.join(self.dir, "uwbd.log")).read()[-3000:])
        self.token = open(os.path.join(self.state, "admin.token")).read().strip()
        gateway_port = self.udp
        if self.loss > 0:
            self.relay = self.spawn([sys.executable, os.path.abspath(__file__), "--relay",
                                     "--relay-listen", str(self.relay_port), "--relay-upstream", str(self.udp),
                                     "--relay-loss", str(self.loss), "--seed", str(a.seed),
                                     "--relay-stats", os.path.join(self.dir, "relay.json")], "relay.log")
            gateway_port = self.relay_port
            time.sleep(0.3)
        slot_kib = max(64, (a.image_kib * 1024 + HEADER_BYTES + 1023) // 1024)
        self.sim = self.spawn([self.bin("uwbsim"), "--scenario", scenario, "--gateway", "127.0.0.1:%d" % gateway_port,
                               "--gateway-key", os.path.join(self.state, "gateway.pub"), "--calibrated", "--quiet",
                               "--release-key", os.path.join(self.dir, "release.pub"),
                               "--flash-slot-kib", str(slot_kib), "--hardware-revision", "1",
                               "--ota-health-check-s", str(a.health_check_s)], "uwbsim.log")

    def devices(self):
        j = self.get("/v1/devices")
        return j.get("devices", []) if isinstance(j, dict) else []

    def wait_ready(self, timeout_s):
        """Every board approved, on 0.1.0, and every one acked the latest config revision."""
        deadline = time.time() + timeout_s
        last = ""
        while time.time() < deadline:
            devs = self.devices()
            cfg = self.get("/v1/config/status") or {}
            latest = int(cfg.get("latest_revision", 0) or 0)
            approved = [d for d in devs if d.get("state") == "DEVICE_STATE_APPROVED"]
            acked = [d for d in approved if latest > 0 and int(d.get("acked_revision", 0) or 0) >= latest]
            msg = "%d boards seen, %d approved, %d acked config revision %d" % (len(devs), len(approved), len(acked), latest)
            if msg != last:
                log(msg)
                last = msg
            if len(acked) == self.args.boards and all(d.get("firmware_version") == OLD_VERSION for d in acked):
                return True
            if self.sim.poll() is not None or self.uwbd.poll() is not None:
                return False
            time.sleep(0.5)
        return False

    def stop(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in reversed(self.procs):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def tag_samples(site, tag_id, start_ns, end_ns, source):
    """t_ns of the tag's stored positions of `source` (POSITION_SOURCE_TAG: the tag's own estimate
    as uwbd received it; POSITION_SOURCE_SERVER: uwbd's) in [start_ns, end_ns)."""
    out = []
    cursor = start_ns
    while True:
        j = site.get("/v1/positions?tag_id=%s&start_ns=%d&end_ns=%d&limit=5000&source=%s"
                     % (tag_id, cursor, end_ns, source))
        if not isinstance(j, dict):
            return out
        rows = j.get("positions", [])
        ts = sorted(int(r.get("t_ns", 0)) for r in rows)
        out += [t for t in ts if t >= cursor]
        if len(rows) < 5000 or not ts:
            return sorted(set(out))
        cursor = ts[-1] + 1


def rollout_events(site, rid):
    out = []
    after = 0
    while True:
        j = site.get("/v1/rollouts/%d/events?after_seq=%d&limit=5000" % (rid, after))
        evs = j.get("events", []) if isinstance(j, dict) else []
        out += evs
        if len(evs) < 5000:
            return out
        after = int(evs[-1]["seq"])


def rate(samples, a_ns, b_ns):
    if b_ns <= a_ns:
        return None
    n = sum(1 for t in samples if a_ns <= t < b_ns)
    return n / ((b_ns - a_ns) / 1e9)


def pct(v):
    return "%.1f %%" % (100 * v)


def run_once(args, loss, run_dir):
    """One site, one rollout. Returns a dict of results (and raises on a set-up error)."""
    site = Site(args, loss, run_dir)
    res = {"loss": loss}
    try:
        site.start()
        t_setup = time.time()
        if not site.wait_ready(args.enrol_timeout_s):
            raise RuntimeError("the site did not come up (every board approved and configured) within %d s; see %s"
                               % (args.enrol_timeout_s, run_dir))
        res["setup_s"] = time.time() - t_setup
        log("site up in %.1f s; settling %d s, then a %d s baseline" % (res["setup_s"], args.settle_s, args.baseline_s))
        time.sleep(args.settle_s)
        base0 = time.time_ns()
        time.sleep(args.baseline_s)
        base1 = time.time_ns()

        payload = os.path.join(run_dir, "app.bin")
        rnd = random.Random(args.seed)
        with open(payload, "wb") as f:
            f.write(bytes(rnd.getrandbits(8) for _ in range(args.image_kib * 1024)))
        image = os.path.join(run_dir, "app.uwbi")
        site.uwbctl("firmware", "sign", "--key", os.path.join(run_dir, "release"), "--version", NEW_VERSION,
                    "--hardware-revision", "1", payload, image)
        res["image_bytes"] = os.path.getsize(image)
        up = json.loads(site.api("firmware", "upload", image))
        image_id = int((up.get("image") or up).get("id"))
        chunk_bytes0 = site.metric("uwbd_ota_chunk_bytes_sent_total")
        chunks0 = site.metric("uwbd_ota_chunks_sent_total")
        t0 = time.time()
        t0_ns = time.time_ns()
        created = json.loads(site.api("rollout", "create", "--image", str(image_id), "--hardware", "1",
                                      "--waves", args.waves, "--max-failure-ratio", str(args.max_failure_ratio),
                                      "--max-anchors-down", str(args.max_anchors_down),
                                      "--download-timeout-s", str(args.download_timeout_s),
                                      "--apply-timeout-s", str(args.apply_timeout_s)))
        rid = int((created.get("rollout") or created).get("id"))
        log("rollout %d of image %d (%d bytes) to %d boards, waves %s" % (rid, image_id, res["image_bytes"], args.boards, args.waves))
        state = ""
        last = ""
        r = {}
        while time.time() - t0 < args.timeout_s:
            r = site.get("/v1/rollouts/%d" % rid) or {}
            r = r.get("rollout", r)
            state = r.get("state", "")
            counts = {}
            for b in r.get("boards", []):
                counts[b.get("state", "?").replace("BOARD_ROLLOUT_STATE_", "").lower()] = counts.get(
                    b.get("state", "?").replace("BOARD_ROLLOUT_STATE_", "").lower(), 0) + 1
            msg = "%s %s" % (state.replace("ROLLOUT_STATE_", "").lower(), " ".join("%s=%d" % kv for kv in sorted(counts.items())))
            if msg != last:
                log("t=%5.1f s: %s" % (time.time() - t0, msg))
                last = msg
            if state in ("ROLLOUT_STATE_COMPLETED", "ROLLOUT_STATE_HALTED", "ROLLOUT_STATE_ABORTED"):
                break
            if site.uwbd.poll() is not None or site.sim.poll() is not None:
                break
            time.sleep(0.25)
        t1 = time.time()
        t1_ns = time.time_ns()
        res["state"] = state.replace("ROLLOUT_STATE_", "")
        res["reason"] = r.get("reason", "")
        res["wall_s"] = t1 - t0
        res["completed"] = state == "ROLLOUT_STATE_COMPLETED"
        res["chunk_bytes"] = site.metric("uwbd_ota_chunk_bytes_sent_total") - chunk_bytes0
        res["chunks"] = site.metric("uwbd_ota_chunks_sent_total") - chunks0
        res["chunk_requests_dropped"] = site.metric("uwbd_ota_chunk_requests_dropped_total")

        # The boards' own reports after the rollout: the Hello of the new image, heard recently.
        time.sleep(2)
        deadline = time.time() + args.settle_after_s
        while time.time() < deadline:
            devs = {d["id"]: d for d in site.devices()}
            if len(devs) == args.boards and all(d.get("firmware_version") == NEW_VERSION for d in devs.values()):
                break
            time.sleep(0.5)
        devs = {d["id"]: d for d in site.devices()}
        now_ms = int(time.time() * 1000)
        boards = r.get("boards", [])
        bricked = []
        for b in boards:
            d = devs.get(b["board_id"], {})
            v = d.get("firmware_version", "")
            seen = now_ms - int(d.get("last_seen_ms", 0) or 0) < 10000
            st = b.get("state", "")
            why = None
            if not seen:
                why = "not heard from for 10 s"
            elif st == "BOARD_ROLLOUT_STATE_SUCCEEDED" and v != NEW_VERSION:
                why = "rollout says succeeded, board runs %s" % v
            elif st in ("BOARD_ROLLOUT_STATE_FAILED", "BOARD_ROLLOUT_STATE_ROLLED_BACK") and v != OLD_VERSION:
                why = "rollout says %s, board runs %s" % (st, v)
            elif st != "BOARD_ROLLOUT_STATE_SUCCEEDED":
                why = "not updated: %s %s (runs %s)" % (st, b.get("reason", ""), v)
            if why:
                bricked.append((b["board_id"], why))
        res["boards_in_rollout"] = len(boards)
        res["succeeded"] = sum(1 for b in boards if b.get("state") == "BOARD_ROLLOUT_STATE_SUCCEEDED")
        res["on_new"] = sum(1 for d in devs.values() if d.get("firmware_version") == NEW_VERSION)
        res["bricked"] = bricked
        if len(boards) != args.boards:
            res["bricked"].append(("(rollout)", "%d boards in the rollout, %d on the site" % (len(boards), args.boards)))

        # Per-tag download windows from the rollout's events.
        events = rollout_events(site, rid)
        res["trials"] = sum(1 for e in events if e.get("state") == "trial")
        res["rolled_back"] = sum(1 for e in events if e.get("state") == "rolled_back")
        windows = {}
        for e in events:
            bid = e.get("board_id")
            st = e.get("state", "").lower()
            at = int(e.get("at_ms", 0) or 0) * 1000000
            w = windows.setdefault(bid, {})
            if st in ("offered", "downloading") and "start" not in w:
                w["start"] = at
            if st == "ready" and "ready" not in w:
                w["ready"] = at
        tag_ids = [b["board_id"] for b in boards if not b.get("anchor")]
        for key, source in (("per_tag", "POSITION_SOURCE_TAG"), ("per_tag_server", "POSITION_SOURCE_SERVER")):
            per_tag = []
            for tid in tag_ids:
                s = tag_samples(site, tid, base0, t1_ns, source)
                w = windows.get(tid, {})
                rb = rate(s, base0, base1)
                rd = rate(s, w["start"], w["ready"]) if "start" in w and "ready" in w else None
                rw = rate(s, t0_ns, t1_ns)
                per_tag.append((tid, rb, rd, rw, (w.get("ready", 0) - w.get("start", 0)) / 1e9))
            res[key] = per_tag
        res["uwbd_drops"] = site.metric("uwbd_datagrams_dropped_total")
        res["kernel_drops"] = site.metric("uwbd_udp_kernel_drops_total")
    finally:
        site.stop()
    sim_log = open(os.path.join(run_dir, "uwbsim.log")).read()
    m = re.search(r"behind the wall clock by at most ([0-9.]+) ms", sim_log)
    res["sim_behind_ms"] = float(m.group(1)) if m else None
    m = re.search(r"(\d+) datagrams sent, (\d+) received", sim_log)
    res["sim_sent"], res["sim_received"] = (int(m.group(1)), int(m.group(2))) if m else (None, None)
    if loss > 0 and os.path.exists(os.path.join(run_dir, "relay.json")):
        res["relay"] = json.load(open(os.path.join(run_dir, "relay.json")))
    return res


def summarise(args, res, first):
    """Prints one run's table; returns the list of targets it missed."""
    misses = []
    loss = res["loss"]
    p = lambda *a: print(*a, flush=True)
    p("")
    p("== %d boards (%d anchors, %d tags at %.1f Hz), %d KiB payload (%d bytes signed image), waves %s, link loss %s"
      % (args.boards, args.anchors, args.boards - args.anchors, args.tag_rate_hz, args.image_kib,
         res.get("image_bytes", 0), args.waves, pct(loss)))
    p("   rates: %s per board, %s for the site (uwbd settings)" % (
        "%d B/s" % args.board_rate if args.board_rate else "default", "%d B/s" % args.site_rate if args.site_rate else "default"))
    need = args.boards * args.image_kib * 1024  # OtaChunk payload bytes (the header goes in the offer)
    p("%-34s %s" % ("rollout", "%s%s" % (res.get("state", "?"), (" (" + res["reason"] + ")") if res.get("reason") else "")))
    p("%-34s %.1f s (target <= %d s)" % ("rollout wall time", res["wall_s"], args.target_s))
    p("%-34s %d of %d boards succeeded, %d run %s" % ("boards", res["succeeded"], res["boards_in_rollout"], res["on_new"], NEW_VERSION))
    p("%-34s %d bytes (%d chunks) for %d x %d payload bytes: %.2f x, %d bytes resent"
      % ("image bytes sent by uwbd", res["chunk_bytes"], res["chunks"], args.boards, args.image_kib * 1024, res["chunk_bytes"] / max(1, need),
         max(0, res["chunk_bytes"] - need)))
    p("%-34s %.0f KiB/s of image over the rollout (chunks sent / wall time)" % ("effective throughput", res["chunk_bytes"] / 1024 / max(1e-9, res["wall_s"])))
    for key, label, gated in (("per_tag", "tag's own", True), ("per_tag_server", "uwbd's", False)):
        rows = res[key]
        base = [t[1] for t in rows if t[1]]
        dl = [(t[1], t[2]) for t in rows if t[1] and t[2] is not None]
        whole = [(t[1], t[3]) for t in rows if t[1] and t[3] is not None]
        durs = [t[4] for t in rows if t[4] > 0]
        p("positions, %s estimate%s:" % (label, "" if gated else " (information)"))
        if base:
            p("%-34s min %.2f, median %.2f Hz over %d tags (%d s before the rollout)"
              % ("  update rate, baseline", min(base), statistics.median(base), len(base), args.baseline_s))
        if dl:
            ratios = [d / b for b, d in dl]
            p("%-34s min %.2f, median %.2f Hz (each tag's own offered..ready, median %.1f s)"
              % ("  update rate, downloading", min(d for _, d in dl), statistics.median(d for _, d in dl),
                 statistics.median(durs) if durs else 0))
            p("%-34s min %.3f, median %.3f%s" % ("  ratio downloading / baseline", min(ratios), statistics.median(ratios),
                                                  " (target: min >= %.2f)" % (1 - args.rate_tolerance) if gated else ""))
            worst = min((t for t in rows if t[1] and t[2] is not None), key=lambda t: t[2] / t[1])
            p("%-34s %s: %.2f -> %.2f Hz" % ("  worst tag", worst[0], worst[1], worst[2]))
            if gated and loss == 0 and min(ratios) < 1 - args.rate_tolerance:
                misses.append("a tag's update rate while downloading fell to %.1f %% of its baseline" % (100 * min(ratios)))
        else:
            p("%-34s none (no tag has both a baseline and a download window)" % "  update rate, downloading")
            if gated and loss == 0:
                misses.append("no tag update rate measured during a download")
        if whole:
            ratios = [w / b for b, w in whole]
            p("%-34s min %.3f, median %.3f (each tag's reboot included)"
              % ("  ratio whole rollout / baseline", min(ratios), statistics.median(ratios)))
    p("%-34s %d%s" % ("boards bricked", len(res["bricked"]), "" if not res["bricked"] else ": " + "; ".join("%s %s" % b for b in res["bricked"][:5])))
    p("%-34s %d boards rebooted into the image on trial, %d rolled back" % ("reboots", res["trials"], res["rolled_back"]))
    p("%-34s uwbsim sent %s, received %s datagrams; uwbd dropped %d, kernel dropped %d; simulation behind the wall clock by at most %s ms"
      % ("traffic", res["sim_sent"], res["sim_received"], res["uwbd_drops"], res["kernel_drops"],
         "%.1f" % res["sim_behind_ms"] if res["sim_behind_ms"] is not None else "?"))
    if "relay" in res:
        rl = res["relay"]
        p("%-34s boards->uwbd %d forwarded, %d dropped (%s); uwbd->boards %d forwarded, %d dropped (%s)"
          % ("relay", rl["up_forwarded"], rl["up_dropped"], pct(rl["up_dropped"] / max(1, rl["up_dropped"] + rl["up_forwarded"])),
             rl["down_forwarded"], rl["down_dropped"], pct(rl["down_dropped"] / max(1, rl["down_dropped"] + rl["down_forwarded"]))))
    if not res["completed"]:
        misses.append("the rollout did not complete (%s %s)" % (res.get("state"), res.get("reason", "")))
    if res["bricked"]:
        misses.append("%d boards bricked or untruthful" % len(res["bricked"]))
    if loss == 0 and res["wall_s"] > args.target_s:
        misses.append("the rollout took %.1f s, above %d s" % (res["wall_s"], args.target_s))
    if first is not None and first is not res and first.get("completed") and res["completed"]:
        p("%-34s %.1f s against %.1f s at %s loss: %.2f x (%+.0f %%)" % ("slowdown", res["wall_s"], first["wall_s"], pct(first["loss"]),
                                                         res["wall_s"] / first["wall_s"], 100 * (res["wall_s"] / first["wall_s"] - 1)))
    for m in misses:
        p("FAIL: " + m)
    if not misses:
        p("PASS")
    return misses


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--boards", type=int, default=50, help="boards on the site, anchors included (default 50)")
    ap.add_argument("--anchors", type=int, default=8, help="anchors among them (default 8)")
    ap.add_argument("--tag-rate-hz", type=float, default=4.0, help="the scenario's [ranging] rate_hz (default 4; the boards run at the rate of uwbd's config push, "
                         "the baseline line prints what they achieved)")
    ap.add_argument("--image-kib", type=int, default=1024, help="payload KiB of the image (default 1024 = 1 MiB)")
    ap.add_argument("--loss", default="0,0.2", help="comma-separated link loss probabilities, one run each (default 0,0.2)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the payload, the scenario and the relay (default 1)")
    ap.add_argument("--waves", default="1,10%,100%", help="rollout waves (default 1,10%%,100%%)")
    ap.add_argument("--max-failure-ratio", type=float, default=0.0)
    ap.add_argument("--max-anchors-down", type=int, default=2)
    ap.add_argument("--board-rate", type=int, default=0, help="uwbd ota_board_rate_bytes_per_s (default: uwbd's)")
    ap.add_argument("--site-rate", type=int, default=0, help="uwbd ota_site_rate_bytes_per_s (default: uwbd's)")
    ap.add_argument("--health-check-s", type=float, default=30, help="uwbsim --ota-health-check-s: the trial's deadline (default 30)")
    ap.add_argument("--download-timeout-s", type=int, default=600)
    ap.add_argument("--apply-timeout-s", type=int, default=120)
    ap.add_argument("--target-s", type=int, default=120, help="rollout wall time target, s (default 120)")
    ap.add_argument("--rate-tolerance", type=float, default=0.05, help="allowed drop of a tag's rate (default 0.05)")
    ap.add_argument("--timeout-s", type=int, default=900, help="give up on a rollout after this long (default 900)")
    ap.add_argument("--enrol-timeout-s", type=int, default=90, help="the site must be up within this long (default 90)")
    ap.add_argument("--settle-s", type=int, default=5, help="seconds after the site is up before the baseline (default 5)")
    ap.add_argument("--baseline-s", type=int, default=20, help="baseline window, s (default 20)")
    ap.add_argument("--settle-after-s", type=int, default=20, help="wait for the boards' new Hellos at most this long (default 20)")
    ap.add_argument("--bin", default=os.environ.get("BIN_DIR", ""), help="directory of uwbd, uwbsim, uwbctl (default build/default/bin)")
    ap.add_argument("--keep", default="", help="keep each run's files (logs, state) under this directory")
    ap.add_argument("--relay", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--relay-listen", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--relay-upstream", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--relay-loss", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--relay-stats", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.relay:
        return run_relay(args.relay_listen, args.relay_upstream, args.relay_loss, args.seed, args.relay_stats)
    if not args.bin:
        args.bin = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "build", "default", "bin")
    for b in ("uwbd", "uwbsim", "uwbctl"):
        if not os.access(os.path.join(args.bin, b), os.X_OK):
            print("ota_rollout_bench: %s not built (cmake --build --preset default --target uwbd uwbsim uwbctl)"
                  % os.path.join(args.bin, b), file=sys.stderr)
            return 2
    if not (1 <= args.anchors < args.boards):
        print("ota_rollout_bench: --anchors must be 1 .. boards - 1", file=sys.stderr)
        return 2
    try:
        losses = [float(x) for x in args.loss.split(",") if x.strip()]
    except ValueError:
        print("ota_rollout_bench: --loss: expected numbers 0..1, got '%s'" % args.loss, file=sys.stderr)
        return 2
    if not losses or any(not (0 <= x < 1) for x in losses):
        print("ota_rollout_bench: --loss: every value must be in [0, 1)", file=sys.stderr)
        return 2
    results = []
    misses = []
    first = None
    for loss in losses:
        if args.keep:
            run_dir = os.path.join(args.keep, "loss-%g" % loss)
            shutil.rmtree(run_dir, ignore_errors=True)
            os.makedirs(run_dir)
        else:
            run_dir = tempfile.mkdtemp(prefix="uwb-ota-bench.")
        log("run at %s link loss in %s" % (pct(loss), run_dir))
        try:
            res = run_once(args, loss, run_dir)
        except (RuntimeError, OSError, ValueError, KeyError) as e:
            print("ota_rollout_bench: %s" % e, file=sys.stderr)
            if not args.keep:
                print("ota_rollout_bench: files kept in %s" % run_dir, file=sys.stderr)
            return 2
        if first is None:
            first = res
        results.append(res)
        misses += summarise(args, res, first)
        if not args.keep:
            shutil.rmtree(run_dir, ignore_errors=True)
    print("")
    if len(results) > 1 and all(r["completed"] for r in results):
        print("closing note: " + "; ".join("at %s loss the rollout took %.1f s, %.2f x the %.1f s at %s"
                                          % (pct(r["loss"]), r["wall_s"], r["wall_s"] / first["wall_s"], first["wall_s"], pct(first["loss"]))
                                          for r in results[1:]))
    print("result: %s" % ("PASS" if not misses else "FAIL (%d target(s) missed)" % len(misses)))
    return 1 if misses else 0


if __name__ == "__main__":
    sys.exit(main())

"""The Python SDK against a real uwbd over loopback: survey management, errors, the live stream."""
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import grpc

import uwb_client

UWBD = os.environ["UWBD_BINARY"]
UWBSIM = os.environ.get("UWBSIM_BINARY", "")
SCENARIO = os.environ.get("UWB_SCENARIO", "")


def free_port(kind=socket.SOCK_STREAM):
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class PythonSdkTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.TemporaryDirectory()
        cls.grpc_port = free_port()
        cfg = os.path.join(cls.dir.name, "uwbd.toml")
        with open(cfg, "w") as f:
            f.write('state_dir = "%s/state"\nhttp_port = %d\ngrpc_port = %d\nudp_port = %d\n'
                    % (cls.dir.name, free_port(), cls.grpc_port, free_port(socket.SOCK_DGRAM)))
        cls.proc = subprocess.Popen([UWBD, "--config", cfg], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        deadline = time.time() + 30
        for line in cls.proc.stdout:
            if b"ready in" in line or time.time() > deadline:
                break
        cls.state = os.path.join(cls.dir.name, "state")
        cls.target = "127.0.0.1:%d" % cls.grpc_port

    @classmethod
    def tearDownClass(cls):
        cls.proc.terminate()
        rc = cls.proc.wait(10)
        cls.dir.cleanup()
        assert rc == 0, "uwbd exit code %d" % rc

    def test_survey_round_trip(self):
        with uwb_client.Client(self.target, state_dir=self.state) as c:
            a = c.add_anchor("P1", 1.0, 2.0, 2.5, notes="py")
            self.assertEqual(a.version, 1)
            b = c.update_anchor("P1", x_m=1.5)
            self.assertEqual(b.version, 2)
            self.assertAlmostEqual(b.x_m, 1.5)
            self.assertAlmostEqual(b.y_m, 2.0)
            added, kept = c.import_csv("id,x,y,z\nP1,0,0,0\nP2,3,0,2\n")
            self.assertEqual(added, ["P2"])
            self.assertEqual(kept, ["P1"])
            self.assertEqual([x.id for x in c.anchors()], ["P1", "P2"])
            self.assertIn("P2,3,0,2", c.export_csv())
            with self.assertRaises(grpc.RpcError) as e:
                c.add_anchor("P1", 0, 0, 0)
            self.assertEqual(e.exception.code(), grpc.StatusCode.ALREADY_EXISTS)
            c.delete_anchor("P2")
            with self.assertRaises(grpc.RpcError) as e:
                c.delete_anchor("P2")
            self.assertEqual(e.exception.code(), grpc.StatusCode.NOT_FOUND)
            self.assertEqual(c.devices(), [])
            self.assertEqual(c.history(5), [])

    def test_bad_token_is_refused_and_watch_raises(self):
        with uwb_client.Client(self.target, token="uwb_0123456789ab_" + "0" * 64) as c:
            with self.assertRaises(grpc.RpcError) as e:
                c.anchors()
            self.assertEqual(e.exception.code(), grpc.StatusCode.UNAUTHENTICATED)
            with self.assertRaises(grpc.RpcError) as e:
                next(c.watch_positions())
            self.assertEqual(e.exception.code(), grpc.StatusCode.UNAUTHENTICATED)

    def test_watch_opens_and_can_be_abandoned(self):
        c = uwb_client.Client(self.target, state_dir=self.state)
        it = c.watch_positions()
        t = threading.Thread(target=lambda: next(it, None), daemon=True)
        t.start()
        time.sleep(0.5)
        self.assertTrue(t.is_alive())  # connected and waiting for updates, no error
        c.close()  # cancels the stream
        t.join(5)
        self.assertFalse(t.is_alive())


@unittest.skipUnless(UWBSIM and SCENARIO, "needs UWBSIM_BINARY and UWB_SCENARIO")
class LivePositionsTest(unittest.TestCase):
    """uwbd (--enroll auto, the scenario's survey) with uwbsim boards in real time: the SDK's
    watch_positions() yields the boards' live PositionUpdates."""

    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        d = self.dir.name
        survey = os.path.join(d, "survey.csv")
        subprocess.run([UWBSIM, "--scenario", SCENARIO, "--write-survey", survey, "--calibrated"],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, timeout=60)
        self.grpc_port, self.udp_port = free_port(), free_port(socket.SOCK_DGRAM)
        cfg = os.path.join(d, "uwbd.toml")
        with open(cfg, "w") as f:
            f.write('state_dir = "%s/state"\nhttp_port = %d\ngrpc_port = %d\nudp_port = %d\n'
                    'enroll = "auto"\nsurvey = "%s"\n'
                    % (d, free_port(), self.grpc_port, self.udp_port, survey))
        self.log = open(os.path.join(d, "uwbd.log"), "wb")
        self.uwbd = subprocess.Popen([UWBD, "--config", cfg], stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.time() + 60
        while not os.path.exists(os.path.join(d, "state", "admin.token")) and time.time() < deadline:
            time.sleep(0.1)
        self.sim = subprocess.Popen([UWBSIM, "--scenario", SCENARIO, "--gateway", "127.0.0.1:%d" % self.udp_port,
                                     "--gateway-key", os.path.join(d, "state", "gateway.pub"), "--calibrated",
                                     "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)

    def tearDown(self):
        self.sim.send_signal(2)
        self.sim.wait(10)
        self.uwbd.terminate()
        rc = self.uwbd.wait(10)
        self.log.close()
        self.dir.cleanup()
        self.assertEqual(rc, 0)

    def test_iterates_live_positions(self):
        got = []
        errors = []

        def consume(c):
            try:
                for u in c.watch_positions():
                    got.append(u)
                    if len(got) >= 10:
                        return
            except Exception as e:  # reported below
                errors.append(e)

        with uwb_client.Client("127.0.0.1:%d" % self.grpc_port, state_dir=os.path.join(self.dir.name, "state")) as c:
            t = threading.Thread(target=consume, args=(c,), daemon=True)
            t.start()
            t.join(120)  # failure bound: enrolment, config push and the first fixes
            self.assertFalse(errors, errors)
            self.assertEqual(len(got), 10, "live updates received: %d" % len(got))
            tags = [d.id for d in c.devices() if d.role == 1]  # ROLE_TAG: the scenario's one tag
            self.assertEqual(len(tags), 1, c.devices())
            for u in got:
                self.assertEqual(u.tag_id, tags[0])
                self.assertGreater(u.t_ns, 0)
            self.assertTrue(any(u.server.valid for u in got))
            self.assertEqual(sorted(u.t_ns for u in got), [u.t_ns for u in got])


if __name__ == "__main__":
    unittest.main()

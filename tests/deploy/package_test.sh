#!/usr/bin/env bash
# The Debian package end to end (ctest uwb_package_test, label `package`; docs/operations.md,
# "Installing the Debian package"):
#   1. CPack makes uwb-rtls_<version>_<arch>.deb from the build tree (CPackConfig.cmake);
#   2. its control data: conffile, maintainer scripts, dependencies from dpkg-shlibdeps;
#   3. `dpkg-deb -x` into a scratch root; the extracted uwbd (with the extracted config and
#      dashboard) runs against uwbsim until positions arrive over REST, the dashboard's index.html
#      is served, and the extracted Python SDK reads the positions over gRPC;
#   4. lintian: no error and no warning that is not overridden (deploy/debian/uwb-rtls.lintian-overrides);
#   5. only as root with CI=true: a real `dpkg -i`, `systemd-analyze verify` of the installed unit,
#      the unit enabled but gated on /etc/uwbd/configured, a reinstall (upgrade path: an edited
#      conffile and a disabled unit are kept), `dpkg --purge`, and a check that every
#      path under the touched directories is as before.
# Usage: package_test.sh BUILD_DIR SOURCE_DIR [PYTHON3] (Debian's /usr/bin/python3 by default: the
# packaged module is for its dist-packages). Takes about 30 s (most of it lintian).
set -euo pipefail
build=$1
src=$2
py=${3:-/usr/bin/python3}
scenario="$src/firmware/sim/scenarios/paper-room.toml"
scratch=$(mktemp -d "${TMPDIR:-/tmp}/uwb-package-test.XXXXXX")
pids=()
dpkg_installed=0
cleanup() {
  if [ "$dpkg_installed" = 1 ]; then dpkg --purge uwb-rtls >/dev/null 2>&1 || true; fi
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$scratch"
}
trap cleanup EXIT
fail() { echo "package_test: FAIL: $*" >&2; exit 1; }
step() { echo "==> $* ($(date +%s.%N | cut -c1-14))"; }

step "cpack"
(cd "$build" && cpack -G DEB --config CPackConfig.cmake -B "$scratch/out" >"$scratch/cpack.log" 2>&1) ||
  { cat "$scratch/cpack.log"; fail "cpack"; }
version=$(sed -n 's/^CMAKE_PROJECT_VERSION:STATIC=//p' "$build/CMakeCache.txt")
deb="$scratch/out/uwb-rtls_${version}_$(dpkg --print-architecture).deb"
[ -f "$deb" ] || fail "no $deb (made: $(ls "$scratch/out"))"

step "control data"
dpkg-deb -e "$deb" "$scratch/control"
[ "$(cat "$scratch/control/conffiles")" = /etc/uwbd/uwbd.toml ] || fail "conffiles: $(cat "$scratch/control/conffiles")"
for s in postinst prerm postrm; do [ -x "$scratch/control/$s" ] || fail "no executable $s"; done
depends=$(dpkg-deb -f "$deb" Depends)
for lib in libc6 libstdc++6 libgrpc++ libsodium23 libsqlite3-0 libsystemd0; do
  grep -q "$lib" <<<"$depends" || fail "Depends lacks $lib (shlibdeps): $depends"
done

step "extract"
root="$scratch/root"
dpkg-deb -x "$deb" "$root"
for f in usr/bin/uwbd usr/bin/uwbctl usr/bin/uwbsim lib/systemd/system/uwbd.service etc/uwbd/uwbd.toml \
  usr/share/uwb-rtls/web/index.html usr/share/doc/uwb-rtls/copyright usr/share/doc/uwb-rtls/changelog.gz \
  usr/lib/python3/dist-packages/uwb_client/__init__.py usr/lib/python3/dist-packages/uwb/v1/positions_pb2.py; do
  [ -e "$root/$f" ] || fail "package lacks /$f"
done
grep -q '^web_root = "/usr/share/uwb-rtls/web"$' "$root/etc/uwbd/uwbd.toml" || fail "uwbd.toml's web_root is not the packaged dashboard"
grep -q '^ExecStart=/usr/bin/uwbd .*--config /etc/uwbd/uwbd.toml' "$root/lib/systemd/system/uwbd.service" || fail "unit ExecStart"
grep -q '^ConditionPathExists=/etc/uwbd/configured$' "$root/lib/systemd/system/uwbd.service" || fail "unit lacks its start condition"

step "extracted uwbd + uwbsim"
free_port() { "$py" -c 'import socket,sys; s=socket.socket(socket.AF_INET, int(sys.argv[1])); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])' "$1"; }
http=$(free_port 1); grpc=$(free_port 1); udp=$(free_port 2)
state="$scratch/state"
mkdir -m 0700 "$state"
"$root/usr/bin/uwbsim" --scenario "$scenario" --write-survey "$scratch/survey.csv" --calibrated --quiet
# The packaged config file, with this run's ports and scratch paths on the command line (flags win).
"$root/usr/bin/uwbd" --config "$root/etc/uwbd/uwbd.toml" --state-dir "$state" --bind 127.0.0.1 \
  --udp-port "$udp" --http-port "$http" --grpc-port "$grpc" --enroll auto --survey "$scratch/survey.csv" \
  --web-root "$root/usr/share/uwb-rtls/web" >"$scratch/uwbd.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 100); do
  grep -q "ready in" "$scratch/uwbd.log" && break
  kill -0 "${pids[0]}" 2>/dev/null || { cat "$scratch/uwbd.log"; fail "uwbd exited"; }
  sleep 0.1
done
grep -q "ready in" "$scratch/uwbd.log" || { cat "$scratch/uwbd.log"; fail "uwbd not ready in 10 s"; }
"$root/usr/bin/uwbsim" --scenario "$scenario" --gateway "127.0.0.1:$udp" --gateway-key "$state/gateway.pub" \
  --calibrated --quiet >"$scratch/uwbsim.log" 2>&1 &
pids+=($!)
# Positions over REST (bearer admin token), the dashboard's index.html, then the same positions
# through the packaged Python SDK (gRPC) with only the scratch root's dist-packages on the path.
PYTHONDONTWRITEBYTECODE=1 "$py" - "$http" "$state/admin.token" "$root/usr/share/uwb-rtls/web/index.html" <<'PY' ||
import json, sys, time, urllib.request
port, token_file, index = sys.argv[1], sys.argv[2], sys.argv[3]
token = open(token_file).read().strip()
deadline = time.time() + 30
n = 0
while time.time() < deadline:
    req = urllib.request.Request("http://127.0.0.1:%s/v1/positions/latest" % port,
                                 headers={"Authorization": "Bearer " + token})
    body = json.load(urllib.request.urlopen(req, timeout=5))
    n = len(body.get("positions", []))
    if n > 0:
        break
    time.sleep(0.2)
if n == 0:
    sys.exit("no position over REST within 30 s")
print("REST: %d tag position(s): %s" % (n, json.dumps(body["positions"][0])[:160]))
page = urllib.request.urlopen("http://127.0.0.1:%s/" % port, timeout=5).read()
if page != open(index, "rb").read():
    sys.exit("GET / is not the packaged index.html")
print("dashboard: / serves the packaged index.html (%d bytes)" % len(page))
PY
  { cat "$scratch/uwbd.log"; fail "REST check"; }
PYTHONDONTWRITEBYTECODE=1 "$py" -I -c '
import sys
sys.path.insert(0, sys.argv[3])
import uwb_client
assert uwb_client.__file__.startswith(sys.argv[3]), uwb_client.__file__
with uwb_client.Client("127.0.0.1:" + sys.argv[1], token=uwb_client.read_token(state_dir=sys.argv[2])) as c:
    p = c.latest_positions()
    assert p, "no positions over gRPC"
    print("Python SDK (%s): %d position(s)" % (uwb_client.__file__, len(p)))
' "$grpc" "$state" "$root/usr/lib/python3/dist-packages" || fail "Python SDK from the package"
for p in "${pids[@]}"; do kill -TERM "$p"; done
wait "${pids[0]}" || fail "uwbd exit code $? at SIGTERM"
wait "${pids[1]}" || true
pids=()

step "lintian"
command -v lintian >/dev/null || fail "lintian is not installed (deploy/install-deps.sh installs it)"
lintian --fail-on error,warning --display-level ">=info" --show-overrides "$deb" | tee "$scratch/lintian.log" ||
  fail "lintian: an error or a warning without an override (above)"

if [ "$(id -u)" -ne 0 ] || [ "${CI:-}" != true ]; then
  step "done (not root with CI=true: no real dpkg -i)"
  exit 0
fi

step "dpkg -i / systemd-analyze verify / dpkg --purge"
if dpkg-query -W -f='${Status}' uwb-rtls 2>/dev/null | grep -q 'installed'; then
  fail "uwb-rtls is already installed on this machine: not touching it"
fi
touched=(/etc /lib/systemd /usr/bin /usr/lib/python3/dist-packages /usr/share/doc /usr/share/lintian
  /usr/share/uwb-rtls /var/lib/systemd /var/lib/uwbd /var/lib/private)
snapshot() { { find "${touched[@]}" 2>/dev/null || true; } | sort; }
snapshot >"$scratch/before"
dpkg_installed=1   # from here on, cleanup purges whatever happens
dpkg -i "$deb" >"$scratch/dpkg.log" 2>&1 || { cat "$scratch/dpkg.log"; fail "dpkg -i"; }
installed_ok=1
check() { if ! "$@"; then echo "package_test: FAIL (installed): $*" >&2; installed_ok=0; fi; }
check test -x /usr/bin/uwbd
check test -f /usr/share/uwb-rtls/web/index.html
check systemd-analyze verify /lib/systemd/system/uwbd.service
check test -L /etc/systemd/system/multi-user.target.wants/uwbd.service
check test ! -e /etc/uwbd/configured
check sh -c "dpkg-query -W -f='\${Conffiles}' uwb-rtls | grep -q /etc/uwbd/uwbd.toml"
check env PYTHONDONTWRITEBYTECODE=1 "$py" -I -c 'import uwb_client'
/usr/bin/uwbd --config /etc/uwbd/uwbd.toml --print-config >"$scratch/print-config" 2>&1 || installed_ok=0
check grep -q 'web_root = "/usr/share/uwb-rtls/web"' "$scratch/print-config"
# Upgrade path (postinst configure with the old version): an operator's edit of the conffile and a
# disabled unit both survive a reinstall of the package.
echo '# edited by package_test' >>/etc/uwbd/uwbd.toml
systemctl disable uwbd.service >/dev/null 2>&1 || installed_ok=0
dpkg -i --force-confold "$deb" >>"$scratch/dpkg.log" 2>&1 || { cat "$scratch/dpkg.log"; installed_ok=0; }
check grep -q '^# edited by package_test$' /etc/uwbd/uwbd.toml
check test ! -e /etc/systemd/system/multi-user.target.wants/uwbd.service
dpkg --purge uwb-rtls >>"$scratch/dpkg.log" 2>&1 || { cat "$scratch/dpkg.log"; fail "dpkg --purge"; }
dpkg_installed=0
snapshot >"$scratch/after"
if ! diff "$scratch/before" "$scratch/after"; then fail "dpkg --purge left the machine changed (diff above: < before, > after)"; fi
[ "$installed_ok" = 1 ] || fail "the installed package (above)"
echo "installed, verified and purged: nothing left"
step "done"

#!/usr/bin/env python3
"""test_install: `meson install` into a DESTDIR, and the installed daemon run from there.

Installs the build into a fresh DESTDIR and checks the tree (bin/avatard and bin/avatar;
DATADIR/avatar with the web client, three.js parts, the default library, controller,
model and tones; SYSCONFDIR/avatar/avatard.json; the systemd unit). The installed avatar
reads the installed library; the installed avatard, started with no --config, reads the
installed config (a room added to it is served), serves the page, three.js and the
library, tells a NOTIFY_SOCKET it is ready (sd_notify READY=1), survives SIGHUP and stops
on SIGTERM. The unit has the settings the service needs and passes
`systemd-analyze verify` (its ExecStart pointed at the DESTDIR copy: the real path exists
only once installed for real). Exit 0 pass, 1 fail, 77 skip (a missing tool; a failure
under CI=true). Every process started here is killed on exit.
"""
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request

BUILD = os.environ["AVATAR_BUILD_ROOT"]
TMP = os.environ.get("AVATAR_TEST_TMP", "/tmp")
failures = 0
checks = 0
children = []


def check(cond, what):
    global failures, checks
    checks += 1
    if not cond:
        failures += 1
        print(f"CHECK failed: {what}", file=sys.stderr)
    return cond


def skip(why):
    if os.environ.get("CI") == "true":
        print(f"FAIL: {why}, and CI=true requires it", file=sys.stderr)
        sys.exit(1)
    print(f"SKIP: {why}")
    sys.exit(77)


def cleanup(*_):
    for p in children:
        if p.poll() is None:
            p.kill()
            p.wait()


signal.signal(signal.SIGTERM, lambda *a: (cleanup(), sys.exit(1)))


def get(port, path):
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=5) as r:
            return r.status, r.read()
    except Exception as e:  # a refused or failed request is a failed check, with its reason
        return getattr(e, "code", -1), str(e).encode()


def install(dest):
    shutil.rmtree(dest, ignore_errors=True)
    r = subprocess.run(["meson", "install", "-C", BUILD, "--destdir", dest, "--no-rebuild",
                        "--quiet"], capture_output=True, text=True, timeout=120)
    check(r.returncode == 0, f"meson install: {r.stdout}{r.stderr}")
    found = [os.path.join(d, "avatard") for d, _, files in os.walk(dest) if "avatard" in files
             and os.path.basename(d) == "bin"]
    if not check(len(found) == 1, f"one bin/avatard under {dest}: {found}"):
        sys.exit(1)
    return os.path.dirname(os.path.dirname(found[0]))  # DESTDIR + prefix


def find_one(root, name, under):
    hits = [os.path.join(d, name) for d, _, files in os.walk(root) if name in files
            and d.endswith(under)]
    check(len(hits) == 1, f"{under}/{name} installed once: {hits}")
    return hits[0] if hits else ""


def check_tree(dest, prefix):
    data = os.path.join(prefix, "share", "avatar")
    for rel in ["bin/avatar", "bin/avatard"]:
        check(os.access(os.path.join(prefix, rel), os.X_OK), f"{rel} is executable")
    for rel in ["client-web/index.html", "client-web/style.css", "client-web/js/app.js",
                "client-web/avatar-proto.js", "client-web/node_modules/three/build/three.module.js",
                "client-web/node_modules/three/examples/jsm/loaders/BVHLoader.js",
                "default-controller.avc", "default-library/library.avl",
                "default-library/manifest.json", "model.avm", "tones.json"]:
        p = os.path.join(data, rel)
        check(os.path.isfile(p) and not os.path.islink(p), f"share/avatar/{rel} is a file")
    check(len(os.listdir(os.path.join(data, "default-library", "clips"))) > 10,
          "the default library's clips")
    config = find_one(dest, "avatard.json", "/avatar")
    unit = find_one(dest, "avatard.service", "/system")
    with open(config) as f:
        cfg = json.load(f)
    lobby = cfg["rooms"]["lobby"]
    for key, path in [("web_root", cfg["web_root"]), ("controller", lobby["controller"]),
                      ("model", lobby["model"])]:
        check(not path.startswith("/") and
              os.path.exists(os.path.join(os.path.dirname(config), path)),
              f"config {key} {path} is relative to the config and exists")
    return data, config, unit


def check_cli(prefix, data):
    r = subprocess.run([os.path.join(prefix, "bin", "avatar"), "library", "info", "--json",
                        os.path.join(data, "default-library")], capture_output=True, text=True)
    check(r.returncode == 0 and json.loads(r.stdout or "{}").get("clips", 0) > 10,
          f"installed avatar reads the installed library: {r.stderr}")


def notify_socket(path):
    s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    if os.path.exists(path):
        os.unlink(path)
    s.bind(path)
    s.settimeout(20)
    return s


def check_daemon(prefix, config, dest):
    # a room of our own in the installed config: served only if avatard read that file
    with open(config) as f:
        cfg = json.load(f)
    cfg["rooms"]["hall"] = dict(cfg["rooms"]["lobby"])
    with open(config, "w") as f:
        json.dump(cfg, f)
    sock_path = os.path.join(dest, "notify.sock")
    sock = notify_socket(sock_path)
    env = dict(os.environ, NOTIFY_SOCKET=sock_path)
    d = subprocess.Popen([os.path.join(prefix, "bin", "avatard"), "--port", "0"], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         cwd="/", start_new_session=True)
    children.append(d)
    line = d.stdout.readline()
    m = re.search(r"serving http://127\.0\.0\.1:(\d+)/", line)
    if not check(m is not None, f"the installed avatard starts: {line}{d.stderr.read() if d.poll() is not None else ''}"):
        return
    port = int(m.group(1))
    try:
        msg = sock.recv(4096).decode()
    except socket.timeout:
        msg = ""
    check("READY=1" in msg, f"sd_notify READY=1 on NOTIFY_SOCKET: '{msg}'")
    st, body = get(port, "/healthz")
    check(st == 200, f"/healthz {st}")
    st, body = get(port, "/")
    check(st == 200 and b"<html" in body.lower(), f"/ serves the installed page: {st}")
    for path in ["/node_modules/three/build/three.module.js", "/avatar-proto.js",
                 "/js/app.js"]:
        st, _ = get(port, path)
        check(st == 200, f"{path}: {st}")
    for room in ["lobby", "hall"]:
        st, body = get(port, f"/library/{room}/manifest.json")
        check(st == 200 and b'"avatar-library"' in body,
              f"{room}'s library from the installed config: {st}")
    d.send_signal(signal.SIGHUP)  # ExecReload
    time.sleep(1.0)
    st, _ = get(port, "/library/hall/manifest.json")
    check(d.poll() is None and st == 200, f"after SIGHUP it still serves: {st}")
    d.send_signal(signal.SIGTERM)
    try:
        rc = d.wait(timeout=10)
    except subprocess.TimeoutExpired:
        rc = None
    check(rc == 0, f"SIGTERM: exit {rc}: {d.stderr.read() if rc is not None else ''}")


def check_unit(prefix, unit, dest):
    with open(unit) as f:
        text = f.read()
    for want in ["Type=notify", "ExecReload=/bin/kill -HUP $MAINPID", "DynamicUser=yes",
                 "ProtectSystem=strict", "StateDirectory=avatar"]:
        check(want in text, f"avatard.service has {want}")
    m = re.search(r"^ExecStart=(\S+) --config (\S+)$", text, re.M)
    if not check(m is not None, "ExecStart=BINDIR/avatard --config CONFIG"):
        return
    check(os.path.isfile(dest + m.group(1)) and os.path.isfile(dest + m.group(2)),
          f"the unit's binary and config are what was installed: {m.group(1)}, {m.group(2)}")
    if not shutil.which("systemd-analyze"):
        skip("systemd-analyze is missing (apt-get install systemd)")
    copy = os.path.join(os.path.dirname(dest), "verify", "avatard.service")
    os.makedirs(os.path.dirname(copy), exist_ok=True)
    with open(copy, "w") as f:
        f.write(text.replace(f"ExecStart={m.group(1)}", f"ExecStart={dest}{m.group(1)}"))
    r = subprocess.run(["systemd-analyze", "verify", copy], capture_output=True, text=True)
    out = (r.stdout + r.stderr).strip()
    check(r.returncode == 0 and out == "", f"systemd-analyze verify: exit {r.returncode}: {out}")
    print(f"systemd-analyze verify avatard.service: exit {r.returncode}, "
          f"{'no warnings' if not out else out}")


def main():
    if not shutil.which("meson"):
        skip("meson is not on PATH")
    dest = os.path.join(TMP, "install", "dest")
    prefix = install(dest)
    data, config, unit = check_tree(dest, prefix)
    check_cli(prefix, data)
    check_daemon(prefix, config, dest)
    check_unit(prefix, unit, dest)
    cleanup()
    print(f"{checks} checks, {failures} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    finally:
        cleanup()

#!/usr/bin/env bash
# setup.sh: the two quick-start commands.
#
#   ./setup.sh start [avatard options]   install what is missing, build, start the daemon
#   ./setup.sh test  [meson test args]   install what is missing, build, run every test
#
# The web client's three.js comes from npm (`npm ci` in client-web/, whose
# node_modules/ the daemon serves); the browser suite needs Debian's chromium
# and playwright-core (`npm ci` in tests/browser/). Neither is committed.
#
# Works on a fresh Debian 12 machine (as root, or a user with sudo). Installing
# is idempotent: packages already there are not touched. .ci/run calls
# `./setup.sh test`.
set -euo pipefail
cd "$(dirname "$0")"

APT_PACKAGES=(gcc libc6-dev pkg-config meson ninja-build
              libuv1-dev libopus-dev libwebsockets-dev libjansson-dev libsndfile1-dev libssl-dev
              libhiredis-dev libsystemd-dev
              zlib1g-dev libsoxr-dev libcairo2-dev  # CRC-32, resampling, render drawing and PNG
              python3 nodejs openssl
              libpocketsphinx-dev pocketsphinx-en-us) # keyword spotting (meson option 'keywords')

install_deps() {
    local missing=() p
    command -v npm >/dev/null || missing+=(npm) # Debian's nodejs comes without it
    for p in "$@" "${APT_PACKAGES[@]}"; do
        dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null | grep -qx installed ||
            missing+=("$p")
    done
    [ ${#missing[@]} -eq 0 ] && return 0
    local sudo=""
    [ "$(id -u)" -ne 0 ] && sudo=sudo
    echo "setup: installing ${missing[*]}"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
        "${missing[@]}" >/dev/null
}

# npm ci in each folder, again only when its package-lock.json changed.
npm_deps() {
    local d
    for d in "$@"; do
        cmp -s "$d/package-lock.json" "$d/node_modules/.ci-lock" 2>/dev/null && continue
        echo "setup: npm ci in $d"
        (cd "$d" && npm ci --no-audit --no-fund --loglevel=error >/dev/null) ||
            { echo "setup: npm ci failed in $d" >&2; exit 1; }
        cp "$d/package-lock.json" "$d/node_modules/.ci-lock"
    done
}

build() {
    [ -f build/build.ninja ] || meson setup build >/dev/null
    ninja -C build --quiet
}

case "${1:-}" in
start)
    install_deps
    npm_deps client-web
    build
    exec ./build/server/avatard "${@:2}"
    ;;
test)
    # browser; the cluster test's own redis-server; the tests' real speech (also
    # for keyword spotting); systemd-analyze for the installed unit; the JSON
    # Schema test (tests/unit/test_schema.py); GStreamer and ffmpeg, the real RTP
    # senders of tests/integration/test_rtp_ingest.c
    install_deps chromium redis-server pocketsphinx-testdata espeak-ng systemd python3-jsonschema \
        gstreamer1.0-tools gstreamer1.0-plugins-base gstreamer1.0-plugins-good ffmpeg
    npm_deps client-web tests/browser
    build
    exec meson test -C build --print-errorlogs "${@:2}"
    ;;
*)
    echo "usage: ./setup.sh start|test [args...]" >&2
    exit 2
    ;;
esac

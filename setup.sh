#!/usr/bin/env bash
# setup.sh: the two quick-start commands.
#
#   ./setup.sh start [avatard options]   install what is missing, build, start the daemon
#   ./setup.sh test  [meson test args]   install what is missing, build, run every test
#
# Works on a fresh Debian 12 machine (as root, or a user with sudo). Installing
# is idempotent: packages already there are not touched. .ci/run calls
# `./setup.sh test`.
set -euo pipefail
cd "$(dirname "$0")"

APT_PACKAGES=(gcc libc6-dev pkg-config meson ninja-build
              libuv1-dev libopus-dev libwebsockets-dev libjansson-dev libsndfile1-dev libssl-dev
              python3 nodejs openssl)

install_deps() {
    local missing=() p
    for p in "${APT_PACKAGES[@]}"; do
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

build() {
    [ -f build/build.ninja ] || meson setup build >/dev/null
    ninja -C build --quiet
}

case "${1:-}" in
start)
    install_deps
    build
    exec ./build/server/avatard "${@:2}"
    ;;
test)
    install_deps
    build
    exec meson test -C build --print-errorlogs "${@:2}"
    ;;
*)
    echo "usage: ./setup.sh start|test [args...]" >&2
    exit 2
    ;;
esac

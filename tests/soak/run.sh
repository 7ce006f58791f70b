#!/bin/sh
# tests/soak/run.sh: a long run of the daemon under steady load with listener
# churn, watching for leaks. Not part of `meson test` nor of CI: run it by
# hand on a quiet machine (issue 11's soak is 30 minutes at 70 % of measured
# capacity).
#
# Starts build/server/avatard on the default controller (room 'lobby', any
# free port, voice relay off as in the capacity benchmark the speaker count
# comes from), runs `avatar loadtest` against it with the AMI voices for
# SOAK_SECONDS, samples the daemon's RSS (VmRSS) and open file descriptors
# before, at the start (every speaker joined, then SOAK_WARMUP_S for queues
# and pools to reach their size), every SOAK_SAMPLE_S and after the load,
# then prints the table and a verdict: under load RSS and fds flat (last
# sample within SOAK_RSS_SLACK_KB / SOAK_FD_SLACK of the start), after it the
# fds back to the idle count; zero loadtest errors, disconnects and
# violations; no "error" line in the daemon's log. Exit 0 when all hold.
#
# Environment (defaults in brackets):
#   SOAK_SECONDS [1800]   length of the load
#   SOAK_SPEAKERS [490]   speakers: 70 % of the capacity measured by
#                         bench_capacity on the 2-core machine (700 speakers
#                         is the largest step with p99 <= 50 ms and no late
#                         events)
#   SOAK_LISTENERS [4]    steady listeners
#   SOAK_CHURN [8]        churning listeners (each joins, stays 1-10 s, leaves)
#   SOAK_RAMP [30]        seconds over which the speakers join
#   SOAK_SAMPLE_S [60]    seconds between samples
#   SOAK_WARMUP_S [60]    seconds after the last join before the start sample
#   SOAK_RELAY [false]    relay the voices to the listeners
#   SOAK_RSS_SLACK_KB [16384], SOAK_FD_SLACK [8]   allowed growth
#   SOAK_BUILD [build]    the build directory
#   SOAK_VOICES [../shared/data/speech/ami]   the voices (--voices)
#   SOAK_OUT [a temp dir] where the logs, samples and loadtest JSON go
set -eu
here=$(cd "$(dirname "$0")/../.." && pwd)
seconds=${SOAK_SECONDS:-1800}
speakers=${SOAK_SPEAKERS:-490}
listeners=${SOAK_LISTENERS:-4}
churn=${SOAK_CHURN:-8}
ramp=${SOAK_RAMP:-30}
sample_s=${SOAK_SAMPLE_S:-60}
warmup=${SOAK_WARMUP_S:-60}
relay=${SOAK_RELAY:-false}
rss_slack=${SOAK_RSS_SLACK_KB:-16384}
fd_slack=${SOAK_FD_SLACK:-8}
build=${SOAK_BUILD:-$here/build}
voices=${SOAK_VOICES:-$here/../shared/data/speech/ami}
out=${SOAK_OUT:-$(mktemp -d /tmp/avatar-soak.XXXXXX)}
[ "$ramp" -lt "$seconds" ] || ramp=$((seconds / 4))
[ $((ramp + warmup + 10)) -lt "$seconds" ] || warmup=$(( (seconds - ramp) / 4 ))
for f in "$build/server/avatard" "$build/server/avatar"; do
    [ -x "$f" ] || { echo "soak: $f is missing: build first (ninja -C build)" >&2; exit 2; }
done
[ -d "$voices" ] || { echo "soak: no voices at $voices (SOAK_VOICES)" >&2; exit 2; }
mkdir -p "$out"

cat >"$out/avatard.json" <<EOF
{"port": 0, "log_level": "warn", "limits": {"connections_per_ip": 100000},
 "rooms": {"lobby": {"controller": "$build/configs/default-controller.avc",
                     "model": "$here/configs/default/model.avm", "voice_relay": $relay}}}
EOF
"$build/server/avatard" --config "$out/avatard.json" >"$out/avatard.out" 2>"$out/avatard.log" &
dpid=$!
lpid=
cleanup() {
    [ -n "$lpid" ] && kill "$lpid" 2>/dev/null || true
    kill -TERM "$dpid" 2>/dev/null || true
    wait "$dpid" 2>/dev/null || true
}
trap cleanup EXIT INT TERM
port=
for _ in $(seq 100); do
    port=$(sed -n 's/.*127\.0\.0\.1:\([0-9]*\)\/.*/\1/p' "$out/avatard.out")
    [ -n "$port" ] && break
    sleep 0.1
done
[ -n "$port" ] || { echo "soak: the daemon did not start:" >&2; cat "$out/avatard.log" >&2; exit 1; }

rss_kb() { sed -n 's/^VmRSS:[[:space:]]*\([0-9]*\).*/\1/p' "/proc/$dpid/status"; }
fds() { ls "/proc/$dpid/fd" | wc -l; }
gauge() { curl -s "http://127.0.0.1:$port/metrics" | sed -n "s/^$1 \\([0-9]*\\)/\\1/p"; }
conns() { gauge avatar_connections; }
sample() { # label t
    printf '%-8s %6s %10s %6s %6s\n' "$1" "$2" "$(rss_kb)" "$(fds)" "$(conns)" >>"$out/samples.txt"
}

echo "soak: avatard pid $dpid on port $port; $speakers speakers, $listeners listeners," \
     "$churn churning, $seconds s (ramp $ramp s); files in $out"
printf '%-8s %6s %10s %6s %6s\n' when t_s rss_kb fds conns >"$out/samples.txt"
sample before 0
cmd="$build/server/avatar loadtest --url ws://127.0.0.1:$port/ --speakers $speakers \
--listeners $listeners --churn $churn --duration $seconds --ramp $ramp --voices $voices --json"
echo "soak: $cmd"
$cmd >"$out/loadtest.json" 2>"$out/loadtest.err" &
lpid=$!
# The load starts once every speaker has joined (the tool encodes the voices
# first, then ramps); "start" is sampled then, "run" every sample_s after.
t0=$(date +%s)
first=
joined=
next=0
while kill -0 "$lpid" 2>/dev/null; do
    t=$(( $(date +%s) - t0 ))
    if [ -z "$joined" ]; then
        [ "$(gauge avatar_speakers)" = "$speakers" ] && joined=$t && sample joined "$t"
    elif [ -z "$first" ]; then
        if [ "$t" -ge $((joined + warmup)) ] && [ "$(gauge avatar_speakers)" = "$speakers" ]; then
            sample start "$t"; first=$t; next=$((t + sample_s))
        fi
    elif [ "$t" -ge "$next" ] && [ "$(gauge avatar_speakers)" = "$speakers" ]; then
        sample run "$t"; next=$((next + sample_s))
    fi
    sleep 1
done
lrc=0
wait "$lpid" || lrc=$?
lpid=
sample end $(( $(date +%s) - t0 ))
cat "$out/samples.txt"

# ==== Verdict ====
# Under load: the last sample against the first (flat). After it: the fds
# are back to what the idle daemon had, and RSS is no higher than under load.
start=$(awk '$1 == "start" {print $3, $4}' "$out/samples.txt")
last=$(awk '$1 == "start" || $1 == "run" {v = $3 " " $4} END {print v}' "$out/samples.txt")
idle=$(awk '$1 == "before" {print $3, $4}' "$out/samples.txt")
end=$(awk '$1 == "end" {print $3, $4}' "$out/samples.txt")
set -- $start $last $idle $end
ok=1
if [ $# -lt 8 ]; then
    echo "verdict: no sample under full load (not every speaker joined, or the run is" \
         "shorter than the warm-up)"; ok=0
else
    rss_growth=$(( $3 - $1 )); fd_growth=$(( $4 - $2 )); fd_left=$(( $8 - $6 ))
    end_rss=$(( $7 - $3 ))
    echo "under load: rss $1 -> $3 kB (growth $rss_growth kB, allowed $rss_slack),"          "fds $2 -> $4 (growth $fd_growth, allowed $fd_slack)"
    echo "idle before/after: rss $5 -> $7 kB, fds $6 -> $8"
    [ "$rss_growth" -le "$rss_slack" ] || { echo "FAIL: RSS grew under load"; ok=0; }
    [ "$end_rss" -le "$rss_slack" ] || { echo "FAIL: RSS after the load above the load's"; ok=0; }
    [ "$fd_growth" -le "$fd_slack" ] || { echo "FAIL: open fds grew under load"; ok=0; }
    [ "$fd_left" -le 0 ] || { echo "FAIL: $fd_left fds left open after the load"; ok=0; }
fi
summary=$(python3 -c '
import json, sys
o = json.load(open(sys.argv[1]))
v = o["violations"]
print(o["errors"], o["disconnects"], v["bad_segment"] + v["out_of_order"] + v["silent"],
      o["events_received"], o["audio_frames_sent"], o.get("churn_connects", 0),
      o.get("churn_disconnects", 0), o["event_latency_ms"]["p99"], o.get("first_error") or "-")
' "$out/loadtest.json" 2>/dev/null) || summary=
if [ -z "$summary" ]; then
    echo "FAIL: loadtest (exit $lrc) wrote no summary:"; cat "$out/loadtest.err"; ok=0
else
    set -- $summary
    echo "loadtest: exit $lrc, errors $1, disconnects $2, violations $3, events $4," \
         "audio frames $5, churn joins $6 / leaves $7, event latency p99 $8 ms"
    [ "$1" -eq 0 ] && [ "$2" -eq 0 ] && [ "$3" -eq 0 ] || {
        shift 8; echo "FAIL: loadtest errors (first: $*)"; ok=0; }
fi
derr=$(grep -ci 'error' "$out/avatard.log" || true)
echo "daemon log: $derr error lines ($out/avatard.log)"
[ "$derr" -eq 0 ] || { grep -i error "$out/avatard.log" | head -5; ok=0; }
if [ "$ok" = 1 ]; then echo "verdict: PASS"; exit 0; fi
echo "verdict: FAIL"
exit 1

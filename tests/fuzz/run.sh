#!/usr/bin/env bash
# Runs every libFuzzer harness for SECONDS each with its seed corpus, and
# prints executions and findings per harness. Usage: run.sh BUILD_DIR SECONDS
# (ninja -C build-fuzz fuzz runs them for 60 s; .ci/run for 20 s). With
# FUZZ_RUNS=N each runs N executions instead (SECONDS is then ignored);
# FUZZ_ONLY="bvh rttm" picks harnesses.
# Inputs are kept small (max_len): a few KiB reach every branch of these
# parsers, and a harness fed 200 KB files runs a hundred times slower.
# Exit status 1 if any harness found a crash, leak or UB report.
set -uo pipefail
bin="$1"; secs="${2:-60}"
src="$(cd "$(dirname "$0")/../.." && pwd)"
data="${AVATAR_SHARED_DATA:-$src/../shared/data}"
work="$bin/fuzz-work"
mkdir -p "$work"
seed() { # name, files...
    local d="$work/corpus-$1"; shift
    mkdir -p "$d"
    for f in "$@"; do [ -f "$f" ] && cp -f "$f" "$d/" 2>/dev/null; done
    echo "$d"
}
# Seeds: the protocol's test vectors (as raw frames and texts), real files.
vec="$work/vectors"; mkdir -p "$vec/bin" "$vec/json"
python3 - "$src/proto/vectors/vectors.json" "$vec" <<'PY' 2>/dev/null || true
import json, sys, os
v = json.load(open(sys.argv[1])); out = sys.argv[2]
cases = v.get("cases", v) if isinstance(v, dict) else v
for i, c in enumerate(cases if isinstance(cases, list) else []):
    if "hex" in c:
        open(os.path.join(out, "bin", "%d" % i), "wb").write(bytes.fromhex(c["hex"]))
    if "text" in c:
        open(os.path.join(out, "json", "%d" % i), "w").write(c["text"])
PY
declare -A corpus maxlen
corpus[proto_frames]="$vec/bin";  maxlen[proto_frames]=8192
corpus[proto_json]="$vec/json";   maxlen[proto_json]=8192
corpus[bvh]=$(seed bvh "$data"/library/bandai-namco/dataset-1/dataset-1_bow_active_001.bvh); maxlen[bvh]=16384
cat > "${corpus[bvh]}/tiny.bvh" <<'BVH'
HIERARCHY
ROOT Hips
{
	OFFSET 0 0 0
	CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
	JOINT Chest
	{
		OFFSET 0 10 0
		CHANNELS 3 Zrotation Xrotation Yrotation
		End Site
		{
			OFFSET 0 5 0
		}
	}
}
MOTION
Frames: 2
Frame Time: 0.033333
0 90 0 0 0 0 0 0 0
1 90 0 5 0 0 10 0 0
BVH
corpus[npy]=$(seed npy); maxlen[npy]=4096
python3 - "${corpus[npy]}/two-frames.npy" <<'PY'
import struct, sys
h = "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 9, 7), }"
h += " " * ((64 - (10 + len(h) + 1) % 64) % 64) + "\n"
rows = [[0.0, 1.0 + 0.1 * j, 0.0, 0.0, 0.0, 0.0, 1.0] for f in range(2) for j in range(9)]
body = b"".join(struct.pack("<7d", *r) for r in rows)
open(sys.argv[1], "wb").write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(h)) + h.encode() + body)
PY
corpus[files]=$(seed files); maxlen[files]=32768
for f in "$src/configs/default/model.avm" "$bin/../../configs/default-controller.avc"; do
    [ -f "$f" ] && { printf '\001' | cat - "$f" > "${corpus[files]}/model-$(basename "$f")"; printf '\002' | cat - "$f" > "${corpus[files]}/ctl-$(basename "$f")"; }
done
lib="$bin/../../configs/default-library/library.avl"
[ -f "$lib" ] && { printf '\000' | cat - "$lib" > "${corpus[files]}/library.avl"; }
corpus[textgrid]=$(seed textgrid "$data"/cospeech/*.TextGrid); maxlen[textgrid]=16384
cat > "${corpus[textgrid]}/tiny.TextGrid" <<'TG'
File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 1.5
tiers? <exists>
size = 1
item []:
    item [1]:
        class = "IntervalTier"
        name = "words"
        xmin = 0
        xmax = 1.5
        intervals: size = 2
        intervals [1]:
            xmin = 0
            xmax = 0.7
            text = "hello"
        intervals [2]:
            xmin = 0.7
            xmax = 1.5
            text = ""
TG
corpus[rttm]=$(seed rttm "$data"/speech/ami/*.rttm); maxlen[rttm]=8192
corpus[prosody_opus]=$(seed prosody_opus); maxlen[prosody_opus]=4096
corpus[config]=$(seed config "$src/configs/avatard.json.in"); maxlen[config]=8192
corpus[rtp]=$(seed rtp); maxlen[rtp]=4096
# two datagrams, each a length byte then RTP (seq 65535, 0) with a 20 ms SILK frame
printf '\017\200\157\377\377\000\000\000\000\000\000\000\001\010\001\002\017\200\157\000\000\000\000\003\300\000\000\000\001\010\001\002' > "${corpus[rtp]}/two.bin"
status=0
printf '%-14s %14s %10s  %s\n' harness executions exec/s result
if [ -n "${FUZZ_RUNS:-}" ]; then limit=(-runs="$FUZZ_RUNS"); else limit=(-max_total_time="$secs"); fi
for h in ${FUZZ_ONLY:-proto_frames proto_json bvh npy files textgrid rttm prosody_opus config rtp}; do
    exe="$bin/fuzz_$h"
    [ -x "$exe" ] || { echo "$h: not built"; status=1; continue; }
    log="$work/$h.log"
    ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
        "$exe" "${limit[@]}" -max_len="${maxlen[$h]}" -print_final_stats=1 \
        -artifact_prefix="$work/$h-" "${corpus[$h]}" >"$log" 2>&1
    rc=$?
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
    speed=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$')
    if [ $rc -eq 0 ]; then res="no crash, leak or UB"; else res="FOUND (see $log)"; status=1; fi
    printf '%-14s %14s %10s  %s\n' "$h" "${runs:-?}" "${speed:-?}" "$res"
done
exit $status

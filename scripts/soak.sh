#!/usr/bin/env bash
# The soak run of docs/reliability.md: `itx node` with the committed weights and its camera on,
# fed by `itx replay --publish BAG --loop --faults SEED` (camera and map dropouts, TF jumps both
# ways, malformed samples every 2 s, a 24 MiB sample every 60 s against a 16 MiB limit) for
# MINUTES, in a private network namespace (nothing leaves this machine). Every 10 s it samples
# the node's RSS, the longest wait between two published frames and the window's counters
# (`itx latency --every 10`). It fails on RSS growth over 5 % after the first minute (the
# median of the last five minutes against that of the second minute), on a gap
# over 1 s between frames while sweeps arrive, or on a 10 s window without frames (what a lost
# static TF does: every sweep skipped). Then it records the node's outputs with `itx replay --record`, stops
# one recording with SIGINT and one with SIGKILL, and reads both bags back (the killed one
# after `itx bag reindex`).
#
#   scripts/soak.sh [MINUTES] [BAG]        (default 30 minutes, bags/sim_test_20001)
#
# MINUTES=0 runs the recording checks alone. The exit status is the soak's verdict.
#
# Needs root for `unshare -n`. ITX=path uses that binary instead of building one. Writes its
# samples to target/soak/ (samples.jsonl, rss.tsv, summary.txt).
set -euo pipefail
cd "$(dirname "$0")/.."

minutes=${1:-30}
bag=${2:-bags/sim_test_20001}

source scripts/lib/dds_run.sh
if [[ -z ${ITX_SOAK_IN_NETNS:-} && -z ${ITX:-} ]]; then
    cargo build --release --quiet
    export ITX=target/release/itx
fi
in_private_netns ITX_SOAK_IN_NETNS "$minutes" "$bag"

out=target/soak
mkdir -p "$out"
start_scratch

export RUST_LOG=${RUST_LOG:-warn}
verdict=0
if ((minutes > 0)); then
rm -f "$out"/*
"$ITX" node --ros-args -r __ns:=/perception -r '~/input/pointcloud:=/lidar/points' \
    -r '~/input/map:=/map' -p 'node.cameras:=[front]' -p node.camera_transport:=compressed \
    -r '~/input/camera/front/image/compressed:=/camera_front/image/compressed' \
    -r '~/input/camera/front/camera_info:=/camera_front/camera_info' \
    -p node.max_sample_mib:=16 -p node.diagnostics_period_s:=1.0 >"$out/node.log" 2>&1 &
node_pid=$!
pids+=("$node_pid")
"$ITX" replay --publish "$bag" --loop --delay 3 --faults 1 >"$out/player.log" 2>&1 &
player_pid=$!
pids+=("$player_pid")

seconds=$((minutes * 60))
printf 'elapsed_s\trss_kib\n' >"$out/rss.tsv"
(
    start=$(date +%s)
    while kill -0 "$node_pid" 2>/dev/null; do
        printf '%s\t%s\n' $(($(date +%s) - start)) \
            "$(awk '/^VmRSS/ {print $2}' "/proc/$node_pid/status")" >>"$out/rss.tsv"
        sleep 10
    done
) &
pids+=($!)
echo "# soak: $bag looped with faults, ${minutes} min, $(nproc) cores"
"$ITX" latency --duration "$seconds" --every 10 --json "$out/whole.json" \
    >"$out/samples.jsonl" 2>"$out/latency.log" || {
    echo "--- latency log"; tail -20 "$out/latency.log"
    echo "--- node log"; tail -20 "$out/node.log"
    exit 1
}
kill -INT "$player_pid"
wait "$player_pid" || true
kill -INT "$node_pid"
node_status=0
wait "$node_pid" || node_status=$?
pids=()

python3 - "$out" "$node_status" <<'PY' | tee "$out/summary.txt" || verdict=1
import json, statistics, sys
out, node_status = sys.argv[1], int(sys.argv[2])
windows = [json.loads(l) for l in open(f"{out}/samples.jsonl") if l.startswith("{")]
rss = [tuple(map(int, l.split())) for l in open(f"{out}/rss.tsv").readlines()[1:] if len(l.split()) == 2]
# Growth: the median of the last five minutes against the median of the second minute.
# Single samples swing by some 10 MiB with the frame in flight (its tensors), so the largest
# sample says more about the swing than the trend; a median of either window is the level.
after_first_minute = [(t, kib) for t, kib in rss if t >= 60]
end = after_first_minute[-1][0] if after_first_minute else 60
second_minute = [kib for t, kib in after_first_minute if t < 120]
last_five = [kib for t, kib in after_first_minute if t > end - 300]
level_at_1 = statistics.median(second_minute) if second_minute else None
level_at_end = statistics.median(last_five) if last_five else None
growth = (level_at_end - level_at_1) / level_at_1 * 100 if level_at_1 else float("nan")
base = after_first_minute[0][1] if after_first_minute else None
gaps = [w["max_frame_gap_ms"] for w in windows if w["max_frame_gap_ms"] is not None]
frames = [w["frames"] for w in windows]
no_tf = sum(w["sweeps_without_transform"] or 0 for w in windows)
lat = [w["pipeline_latency"]["p50_ms"] for w in windows if w["pipeline_latency"]]
whole = json.load(open(f"{out}/whole.json"))
failures = []
if not (growth <= 5.0): failures.append(f"RSS grew {growth:.1f} % after the first minute")
if max(gaps, default=1e9) > 1000.0: failures.append(f"a gap of {max(gaps):.0f} ms between frames")
if min(frames, default=0) == 0: failures.append("a 10 s window without frames")
if node_status != 0: failures.append(f"the node exited with {node_status}")
print(f"windows (10 s): {len(windows)}; frames {sum(frames)} ({min(frames, default=0)}..{max(frames, default=0)} per window)")
print(f"RSS: first sample {rss[0][1] / 1024:.0f} MiB, at 1 min {base / 1024:.0f} MiB, max after {max(k for _, k in after_first_minute) / 1024:.0f} MiB, last {rss[-1][1] / 1024:.0f} MiB")
print(f"RSS median of the second minute {level_at_1 / 1024:.1f} MiB, of the last five {level_at_end / 1024:.1f} MiB: growth {growth:.2f} %")
median_gap = sorted(gaps)[len(gaps) // 2] if gaps else float("nan")
print(f"longest gap between frames: {max(gaps, default=float('nan')):.0f} ms (median of the windows' longest: {median_gap:.0f} ms)")
print(f"pipeline latency p50 per window: {min(lat, default=0):.0f}..{max(lat, default=0):.0f} ms; whole run p50/p99 {whole['pipeline_latency']['p50_ms']:.0f}/{whole['pipeline_latency']['p99_ms']:.0f} ms")
print(f"sweeps processed {whole['sweeps_processed']}, superseded {whole['sweeps_superseded']}, without transform {no_tf} (right after the TF jumps)")
print("PASS" if not failures else "FAIL: " + "; ".join(failures))
sys.exit(1 if failures else 0)
PY
grep -h "faults injected" "$out/player.log" | tee -a "$out/summary.txt" || true
fi

# Recordings stopped by SIGINT and by SIGKILL are both read back.
for signal in INT KILL; do
    rec=$work/rec_$signal
    "$ITX" replay "$bag" --record "$rec" --record-inputs >/dev/null 2>&1 &
    rec_pid=$!
    while kill -0 "$rec_pid" 2>/dev/null &&
        [[ $(stat -c %s "$rec"/*.mcap 2>/dev/null || echo 0) -lt 3000000 ]]; do sleep 0.2; done
    kill -"$signal" "$rec_pid"
    wait "$rec_pid" 2>/dev/null || true
    [[ $signal == KILL ]] && "$ITX" bag reindex "$rec" | tail -1
    echo "SIG$signal recording: $("$ITX" info "$rec" | grep -E '^Messages')" | tee -a "$out/summary.txt"
    "$ITX" replay "$rec" --pointcloud-topic /lidar/points 2>/dev/null | grep -E "frames," |
        tee -a "$out/summary.txt" || verdict=1
done
exit "$verdict"

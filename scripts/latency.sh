#!/usr/bin/env bash
# The node's latency as a user's stack sees it, in one command: `itx node` with the committed
# weights, `itx replay --publish BAG --loop` as the sensor (20 Hz sweeps) and `itx latency` as
# the subscriber, all on this machine in a private network namespace (nothing leaves it), for
# SECONDS. Prints the pipeline latency and processing time p50 / p90 / p99, frames/s and the
# sweeps superseded, then the same bag's in-process replay (front end + model per frame, no
# DDS) on the idle machine (docs/performance.md).
#
#   scripts/latency.sh [--secure] [SECONDS] [BAG]
#
# --secure: the same with DDS Security (a keystore made by scripts/keystore.sh, an enclave
# each, ROS_SECURITY_STRATEGY=Enforce; docs/security.md), built with `--features security`.
# Needs root for `unshare -n` (as the DDS tests do). ITX=path uses that binary instead of
# building one.
set -euo pipefail
cd "$(dirname "$0")/.."

secure=0
case ${1:-} in
    --secure) secure=1; shift ;;
    --plain) shift ;;  # the re-executed run's "not --secure"
esac
seconds=${1:-30}
bag=${2:-bags/sim_test_20001}

source scripts/lib/dds_run.sh
if [[ -z ${ITX_LATENCY_IN_NETNS:-} && -z ${ITX:-} ]]; then
    features=()
    ((secure)) && features=(--features security)
    cargo build --release --quiet "${features[@]}"
    export ITX=target/release/itx
fi
in_private_netns ITX_LATENCY_IN_NETNS "$([[ $secure == 1 ]] && echo --secure || echo --plain)" \
    "$seconds" "$bag"

start_scratch

node_enclave=() player_enclave=() probe_enclave=()
if ((secure)); then
    ks=$work/keystore
    scripts/keystore.sh create "$ks"
    scripts/keystore.sh enclave "$ks" /perception/itx \
        "rt/perception/* rt/diagnostics rr/perception/interaction_transformer/*" \
        "rt/lidar/points rt/map rt/tf rt/tf_static rt/clock rq/perception/interaction_transformer/*"
    scripts/keystore.sh enclave "$ks" /sensors/player "rt/*" ""
    scripts/keystore.sh enclave "$ks" /tools/latency "" "rt/perception/* rt/diagnostics"
    export ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE=$ks
    node_enclave=(--enclave /perception/itx)
    player_enclave=(--enclave /sensors/player)
    probe_enclave=(--enclave /tools/latency)
fi >/dev/null 2>&1

export RUST_LOG=${RUST_LOG:-warn}
"$ITX" node --ros-args -r __ns:=/perception -r '~/input/pointcloud:=/lidar/points' \
    -r '~/input/map:=/map' "${node_enclave[@]}" >"$work/node.log" 2>&1 &
pids+=($!)
"$ITX" replay --publish "$bag" --loop --delay 3 "${player_enclave[@]}" >"$work/player.log" 2>&1 &
pids+=($!)
echo "# $( ((secure)) && echo "DDS Security on" || echo "no DDS Security"), $bag looped, ${seconds} s, $(nproc) cores"
if ! "$ITX" latency --duration "$seconds" "${probe_enclave[@]}" 2>"$work/latency.log"; then
    echo "--- latency log (tail)"; tail -20 "$work/latency.log"
    echo "--- node log (tail)"; tail -20 "$work/node.log"
    echo "--- player log (tail)"; tail -20 "$work/player.log"
    exit 1
fi

# The same bag replayed in one process, with the node and the player stopped: the front end and
# the model alone, every sweep, no DDS.
for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
wait 2>/dev/null || true
pids=()
echo
echo "# in-process replay of $bag, every sweep (\`itx replay\`, no DDS, node and player stopped)"
"$ITX" replay "$bag" 2>"$work/replay.log" | grep -E "frames,|^frame latency"


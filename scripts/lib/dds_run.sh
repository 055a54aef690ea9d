# Sourced by the scripts that run DDS participants (latency.sh, soak.sh): the private network
# namespace they run in, as the DDS tests do, and the scratch directory and background
# processes they clean up on exit.

# in_private_netns MARKER ARG...: unless the variable MARKER is set, re-executes the calling
# script with ARGs inside a new network namespace whose loopback is up with multicast on, so
# no DDS traffic leaves it (needs root for `unshare -n`). Returns only inside the namespace.
in_private_netns() {
    local marker=$1
    shift
    [[ -n ${!marker:-} ]] && return 0
    export "$marker"=1
    exec unshare -n bash -c 'ip link set lo up && ip link set lo multicast on && exec "$0" "$@"' \
        "$0" "$@"
}

# start_scratch: sets `work` to a new scratch directory and `pids` to an empty list; on exit
# every process in `pids` gets SIGINT and is waited for, and `work` is removed.
start_scratch() {
    work=$(mktemp -d)
    pids=()
    trap stop_scratch EXIT
}

stop_scratch() {
    for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
    wait 2>/dev/null || true
    rm -rf "$work"
}

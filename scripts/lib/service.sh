# shellcheck shell=bash
# Shell functions shared by the scripts that run the watchdog service (scripts/soak.sh,
# scripts/service_latency.sh). Source it from the repository root:
#
#   . scripts/lib/service.sh
#   service_start "$OUT" "$BIN" watchdog --cell ... --listen 127.0.0.1:0 ...
#   ... clients against 127.0.0.1:$SERVICE_PORT ...
#   service_stop

. scripts/lib/revision.sh

# service_start DIR COMMAND...: starts the server COMMAND in the background (stdout in
# DIR/server.out, stderr in DIR/server.err), waits up to 10 s for its "listening on" line and sets
# SERVICE_PID and SERVICE_PORT. The server is killed if the calling script exits before
# service_stop. Exits 1 with a message if the server does not start.
service_start() {
  local dir=$1
  shift
  "$@" >"$dir/server.out" 2>"$dir/server.err" &
  SERVICE_PID=$!
  trap 'kill "$SERVICE_PID" 2>/dev/null || true' EXIT
  SERVICE_PORT=""
  for _ in $(seq 100); do
    SERVICE_PORT=$(sed -n 's/^listening on 127\.0\.0\.1:\([0-9]*\) .*/\1/p' "$dir/server.out")
    [ -n "$SERVICE_PORT" ] && break
    kill -0 "$SERVICE_PID" 2>/dev/null || break
    sleep 0.1
  done
  if [ -z "$SERVICE_PORT" ]; then
    echo "$(basename "$0"): the server did not start: $*" >&2
    cat "$dir/server.err" >&2
    exit 1
  fi
}

# service_stop: SIGINT to the server started by service_start, then waits for its summary.
service_stop() {
  kill -INT "$SERVICE_PID"
  wait "$SERVICE_PID"
  trap - EXIT
}

# load_average: the machine's 1, 5 and 15 minute load averages.
load_average() { cut -d' ' -f1-3 /proc/loadavg; }

# Sourced by the protocol scripts: `job` runs one command with its output under $LOGS and
# prints its time; `pool` runs lines of such commands $LANES at a time.
job() {  # job NAME COMMAND...: its stdout to $LOGS/NAME.log, stderr to NAME.err; its time
  local t=$(date +%s)
  if "${@:2}" > "$LOGS/$1.log" 2> "$LOGS/$1.err"; then
    echo "$1: $(( $(date +%s) - t )) s"
  else
    echo "$1: FAILED after $(( $(date +%s) - t )) s (see $LOGS/$1.err)"; return 1
  fi
}
pool() {  # pool LINE...: each line a command of the exported functions, LANES at a time
  printf '%s\0' "$@" | xargs -0 -P "$LANES" -I{} bash -c '{}'
}
export -f job

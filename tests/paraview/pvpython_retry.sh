# Sourced by the ParaView checks; needs $pvpython set.
#
# pv ARGS: pvpython ARGS, again when ParaView could not open the display. On a loaded
# machine its first connection to Xvfb fails now and then ("bad X server connection",
# then SIGABRT) while the server itself stays up (seen here with the other core busy).
pv() {
  local try err
  err=$(mktemp)
  for try in 1 2 3 4 5 6 7 8; do
    if "$pvpython" "$@" 2> "$err"; then
      cat "$err" >&2
      rm -f "$err"
      return 0
    fi
    if ! grep -q "bad X server connection" "$err"; then
      cat "$err" >&2
      rm -f "$err"
      return 1
    fi
    echo "pvpython could not open the display (try $try of 8)" >&2
    sleep "$try"
  done
  cat "$err" >&2
  rm -f "$err"
  return 1
}

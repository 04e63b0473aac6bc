#!/bin/sh
# Smoke test of the VM's CAN stack with can-utils: frames sent with cansend on vcan0 come back through candump,
# byte for byte, classic and extended identifiers. Handshake, no sleeps: cansend starts only once candump's raw
# socket is registered on vcan0 (/proc/net/can/rcvlist_all lists it).
set -eu
out=$(mktemp)
trap 'rm -f "$out"' EXIT

receivers() { grep -c '^ *vcan0 ' /proc/net/can/rcvlist_all 2>/dev/null || true; }
before=$(receivers)
candump -L -n 3 -T 20000 vcan0 > "$out" &
pid=$!
i=0
while [ "$(receivers)" -le "$before" ]; do
    i=$((i + 1)); [ $i -lt 20000 ] || { echo "smoke: candump never opened vcan0" >&2; exit 1; }
    kill -0 $pid 2>/dev/null || { echo "smoke: candump died" >&2; exit 1; }
done
cansend vcan0 123#DEADBEEF
cansend vcan0 1F334455#0011223344556677
cansend vcan0 7FF#
wait $pid
got=$(awk '{ print $2, $3 }' "$out")
want="vcan0 123#DEADBEEF
vcan0 1F334455#0011223344556677
vcan0 7FF#"
if [ "$got" != "$want" ]; then
    echo "smoke: candump saw:"; cat "$out"; echo "smoke: expected:"; echo "$want"; exit 1
fi
echo "smoke: cansend -> vcan0 -> candump OK (3 frames)"

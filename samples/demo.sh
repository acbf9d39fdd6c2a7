#!/usr/bin/env bash
# The headless demo for now: what the native plugin links, then a scripted prop motion published over
# zenoh by the C++ plugin and received by the Python and C# subscribers in their own processes.
# (The tracker on the bundled RGB-D sequence replaces the scripted motion when it lands.)
set -euo pipefail
cd "$(dirname "$0")/.."
export LD_LIBRARY_PATH="$PWD/build/native/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
port=$(( 20000 + RANDOM % 20000 ))

echo "== the native plugin"
build/native/bin/vrprop_hello

echo "== publishing 10 frames of cup + pizza (C++), received by Python and C# subscribers"
.venv/bin/vrprop listen --listen --port "$port" --count 30 --duration 30 > build/demo-python.txt 2> build/demo-python.err &
py=$!
( cd build/csharp && mono VRPropListen.exe --listen --port $((port + 1)) --count 30 --duration 30 ) > build/demo-csharp.txt 2> build/demo-csharp.err &
cs=$!
for p in "$port" $((port + 1)); do  # wait until both subscribers listen
  for _ in $(seq 100); do (exec 3<>/dev/tcp/127.0.0.1/$p) 2>/dev/null && break; sleep 0.1; done
done
build/native/bin/vrprop_scripted_publisher --connect --endpoint "tcp/127.0.0.1:$port" --endpoint "tcp/127.0.0.1:$((port + 1))" \
  --props cup,pizza:2 --count 10 --rate 10 --settle-ms 500
wait $py $cs
echo "-- Python (vrprop listen), first lines:"
head -n 3 build/demo-python.txt | cut -c1-160
tail -n 1 build/demo-python.err
echo "-- C# (VRPropListen.exe), first lines:"
head -n 3 build/demo-csharp.txt | cut -c1-160
tail -n 1 build/demo-csharp.err

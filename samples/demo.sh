#!/usr/bin/env bash
# `make demo`: tracking end to end. A short egocentric sequence (the box and the pizza over the
# ArUco board, fingers over the box) is rendered once into build/demo/sequence; vrprop-track (C++,
# the native tracker) tracks it and publishes over zenoh; `vrprop listen` (Python) and
# VRPropListen.exe (C#) receive every message in their own processes; `vrprop report` scores what
# the Python subscriber received against the ground truth and writes demo-output/.
#   DEMO_FRAMES (default 48), DEMO_SEED (default 1) choose the sequence; DEMO_SEQUENCE (default
#   build/demo/sequence) and DEMO_OUT (default demo-output) where it and the results go.
set -euo pipefail
cd "$(dirname "$0")/.."
export LD_LIBRARY_PATH="$PWD/build/native/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
frames=${DEMO_FRAMES:-48}
seed=${DEMO_SEED:-1}
seq=${DEMO_SEQUENCE:-build/demo/sequence}
out=${DEMO_OUT:-demo-output}
recipe="box,pizza hand frames=$frames seed=$seed"
port=$(( 20000 + RANDOM % 20000 ))
messages=$(( frames * 4 ))  # per frame: a state per prop, the frame bundle, the camera pose

if [ "$(cat "$seq/recipe" 2>/dev/null)" != "$recipe" ]; then
  echo "== rendering the demo sequence ($recipe) into $seq"
  rm -rf "$seq"
  .venv/bin/vrprop synth sequence --props box,pizza --condition hand --frames "$frames" --seed "$seed" --out "$seq"
  echo "$recipe" > "$seq/recipe"
else
  echo "== the demo sequence is in $seq ($recipe)"
fi

rm -rf "$out" && mkdir -p "$out"
echo "== vrprop-track (C++) tracks it and publishes; Python and C# subscribers receive"
.venv/bin/vrprop listen --listen --port "$port" --quiet --record "$out/received.jsonl" --count "$messages" --idle 20 \
  --duration 600 2> "$out/listen-python.log" &
py=$!
( cd build/csharp && exec mono VRPropListen.exe --listen --port $((port + 1)) --quiet --count "$messages" --idle 20 \
  --duration 600 ) > "$out/listen-csharp.log" 2>&1 &
cs=$!
for p in "$port" $((port + 1)); do  # wait until both subscribers listen
  for _ in $(seq 100); do (exec 3<>/dev/tcp/127.0.0.1/$p) 2>/dev/null && break; sleep 0.1; done
done
build/native/bin/vrprop-track "$seq" --connect --endpoint "tcp/127.0.0.1:$port" --endpoint "tcp/127.0.0.1:$((port + 1))" \
  --wait-subscribers 10 --out "$out/results.json"
wait $py $cs || true
echo "-- Python subscriber: $(tail -n 1 "$out/listen-python.log")"
echo "-- C# subscriber:     $(tail -n 1 "$out/listen-csharp.log")"

echo "== vrprop report: the received poses against the ground truth"
.venv/bin/vrprop report "$seq" --results "$out/results.json" --received "$out/received.jsonl" --out "$out" > /dev/null
sed -n '/^| prop/,/^$/p;/^| messages/,/^$/p;/^| capture/,/^$/p' "$out/report.md"
echo "$out/: report.md, contact_sheet.jpg, tracking.gif, errors.png, latency.png, results.json, received.jsonl"

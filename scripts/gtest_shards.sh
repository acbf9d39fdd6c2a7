#!/usr/bin/env bash
# Runs one gtest binary as SHARDS processes side by side (gtest's own sharding: each process runs
# every SHARDS-th test), one JUnit XML each under XML_DIR, and prints their output one after
# another. The suite is mostly one thread, so on this 2-core machine two shards use the idle core
# (the sanitized run 105 -> 66 s).
# Exits with the first failing shard's status (0 when every shard passed).
# usage: gtest_shards.sh BINARY XML_DIR [SHARDS]   (extra environment, e.g. LSAN_OPTIONS, passes through)
set -uo pipefail
binary=$1 xml_dir=$2 shards=${3:-2}
name=$(basename "$binary")
mkdir -p "$xml_dir"
pids=()
for ((i = 0; i < shards; i++)); do
  GTEST_TOTAL_SHARDS=$shards GTEST_SHARD_INDEX=$i GTEST_OUTPUT="xml:$xml_dir/$name-shard$i.xml" \
    "$binary" > "$xml_dir/$name-shard$i.log" 2>&1 &
  pids+=($!)
done
rc=0
for ((i = 0; i < shards; i++)); do
  wait "${pids[$i]}"; status=$?
  echo "== $name shard $((i + 1))/$shards (exit status $status)"
  cat "$xml_dir/$name-shard$i.log"
  [ $rc -ne 0 ] || rc=$status
done
exit $rc

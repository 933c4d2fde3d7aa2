#!/bin/bash
# Cold dependency build of each engine crate (trivial main), one after another, at nice 19.
export CARGO_TARGET_DIR=/var/tmp/engine-bench/target
cd /var/tmp/engine-bench
for p in bench-candle bench-burn bench-burn021 bench-tract; do
  echo "== $p start $(date +%T) load: $(cut -d' ' -f1-3 /proc/loadavg)"
  s=$(date +%s.%N)
  nice -n 19 cargo build --release -p $p > logs/build-$p.log 2>&1
  rc=$?
  e=$(date +%s.%N)
  n=$(grep -c "Compiling" logs/build-$p.log)
  echo "== $p rc=$rc wall=$(echo "$e - $s" | bc) s crates_compiled=$n end $(date +%T) load: $(cut -d' ' -f1-3 /proc/loadavg)"
done

#!/bin/bash
# Interleaved benchmark driver. Every run: nice -n 19, one thread (RAYON_NUM_THREADS=1; tract is
# single-threaded by default). Each line of results/*.txt is one process run.
#   ./bench.sh fwd ROUNDS ITERS     forward, batch 1, 256x256
#   ./bench.sh train ROUNDS STEPS   training step, batch 8, 128x128 crops
set -u
export RAYON_NUM_THREADS=${THREADS:-1}
T=/var/tmp/engine-bench/target/release
mkdir -p results
what=$1; rounds=$2; iters=$3
out=results/$what-$(date +%H%M%S).txt
echo "# $what rounds=$rounds iters=$iters RAYON_NUM_THREADS=$RAYON_NUM_THREADS start $(date +%T) load $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a $out
run() { echo "+ $*" >&2; nice -n 19 "$@" 2>/dev/null | sed "s/engine=burn-flex /engine=${RENAME:-burn-flex} /" | tee -a $out; }
for r in $(seq 1 $rounds); do
  if [ $what = fwd ]; then
    for m in ${MODELS:-a b c}; do
      for e in ${ENGINES:-candle burn-ndarray burn-flex burn021 tract}; do
        case $e in
          candle) for dw in ${CANDLE_DW:-custom}; do run $T/bench-candle --mode fwd --model $m --dw $dw --iters $iters; done ;;
          burn-ndarray) for dw in ${BURN_DW:-merged}; do run $T/bench-burn --backend ndarray --mode fwd --model $m --dw $dw --iters $iters; done ;;
          burn-flex) for dw in ${BURN_DW:-merged}; do run $T/bench-burn --backend flex --mode fwd --model $m --dw $dw --iters $iters; done ;;
          burn-flex-nosimd) for dw in ${BURN_DW:-merged}; do RENAME=burn-flex-nosimd run $T/bench-burn-nosimd --backend flex --mode fwd --model $m --dw $dw --iters $iters; done ;;
          burn021) for dw in ${BURN_DW:-merged}; do run $T/bench-burn021 --mode fwd --model $m --dw $dw --iters $iters; done ;;
          tract) for dw in ${TRACT_DW:-merged}; do run $T/bench-tract --model $m --dw $dw --iters $iters; done ;;
        esac
      done
    done
  else
    for m in ${MODELS:-b c}; do
      for e in ${ENGINES:-candle burn-ndarray burn-flex burn021}; do
        case $e in
          candle) for dw in ${CANDLE_DW:-custom}; do run $T/bench-candle --mode train --model $m --dw $dw --iters $iters --size 128 --batch 8; done ;;
          burn-ndarray) for dw in ${BURN_DW:-merged}; do run $T/bench-burn --backend ndarray --mode train --model $m --dw $dw --iters $iters --size 128 --batch 8; done ;;
          burn-flex) for dw in ${BURN_DW:-merged}; do run $T/bench-burn --backend flex --mode train --model $m --dw $dw --iters $iters --size 128 --batch 8; done ;;
          burn-flex-nosimd) for dw in ${BURN_DW:-merged}; do RENAME=burn-flex-nosimd run $T/bench-burn-nosimd --backend flex --mode train --model $m --dw $dw --iters $iters --size 128 --batch 8; done ;;
          burn021) for dw in ${BURN_DW:-merged}; do run $T/bench-burn021 --mode train --model $m --dw $dw --iters $iters --size 128 --batch 8; done ;;
        esac
      done
    done
  fi
done
echo "# end $(date +%T) load $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a $out

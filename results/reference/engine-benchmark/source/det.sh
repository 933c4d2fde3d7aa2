#!/bin/bash
# Determinism: the same short training (model b, seed 3, 5 AdamW steps, batch 8 x 128^2) run twice
# as separate processes per engine and thread count; the saved safetensors weights are compared
# byte for byte (cmp), and across thread counts.
T=/var/tmp/engine-bench/target/release
O=/var/tmp/engine-bench/out/det; mkdir -p $O
for th in 1 2; do
  for rep in 1 2; do
    RAYON_NUM_THREADS=$th nice -n 19 $T/bench-candle --mode det --model b --dw custom --iters 5 --size 128 --batch 8 --seed 3 --out $O/candle-t$th-r$rep.safetensors 2>/dev/null | grep -o "losses=.*"
    RAYON_NUM_THREADS=$th nice -n 19 $T/bench-candle --mode det --model b --dw grouped --iters 5 --size 128 --batch 8 --seed 3 --out $O/candlegrouped-t$th-r$rep.safetensors 2>/dev/null | grep -o "losses=.*"
    for be in flex ndarray; do
      RAYON_NUM_THREADS=$th nice -n 19 $T/bench-burn --backend $be --mode det --model b --iters 5 --size 128 --batch 8 --seed 3 --out $O/burn-$be-t$th-r$rep.safetensors 2>/dev/null | grep -o "losses=.*"
    done
  done
done
cd $O
for e in candle candlegrouped burn-flex burn-ndarray; do for th in 1 2; do echo -n "$e threads=$th run1 vs run2 (tensors by name): "; python3 /var/tmp/engine-bench/compare_st.py $e-t$th-r1.safetensors $e-t$th-r2.safetensors; done; echo -n "$e threads=1 vs threads=2 (tensors by name): "; python3 /var/tmp/engine-bench/compare_st.py $e-t1-r1.safetensors $e-t2-r1.safetensors; done
for e in candle candlegrouped burn-flex burn-ndarray; do
  for th in 1 2; do
    if cmp -s $e-t$th-r1.safetensors $e-t$th-r2.safetensors; then r=identical; else r=DIFFERENT; fi
    echo "$e threads=$th run1 vs run2: $r  $(sha256sum $e-t$th-r1.safetensors | cut -c1-16) $(sha256sum $e-t$th-r2.safetensors | cut -c1-16)"
  done
  if cmp -s $e-t1-r1.safetensors $e-t2-r1.safetensors; then r=identical; else r=DIFFERENT; fi
  echo "$e threads=1 vs threads=2: $r"
done

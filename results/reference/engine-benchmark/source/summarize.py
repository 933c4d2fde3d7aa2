#!/usr/bin/env python3
"""Summarise results/*.txt lines: median over runs (rounds) of each run's per-iteration median."""
import re, sys, statistics as st, collections
rows = collections.defaultdict(list)
for path in sys.argv[1:]:
    for line in open(path):
        if not line.startswith('engine='):
            continue
        kv = dict(re.findall(r'(\w+)=("[^"]*"|\S+)', line))
        key = (kv['engine'], kv['model'], kv['dw'], kv['mode'], kv.get('threads_env', ''))
        rows[key].append(kv)
for key in sorted(rows):
    runs = rows[key]
    if key[3] == 'fwd':
        c = st.median(float(r['cpu_ms_med']) for r in runs); w = st.median(float(r['wall_ms_med']) for r in runs)
        lo = min(float(r['cpu_ms_min']) for r in runs)
        print(f"{key[0]:15s} {key[1]} {key[2]:14s} fwd  params={runs[0]['params']:>8s} gmacs={runs[0]['gmacs']} cpu_ms={c:7.1f} (min {lo:7.1f}) wall_ms={w:7.1f} runs={len(runs)} out_mean={runs[0]['out_mean']}")
    else:
        c = st.median(float(r['cpu_s_med']) for r in runs); w = st.median(float(r['wall_s_med']) for r in runs)
        lo = min(float(r['cpu_s_min']) for r in runs)
        print(f"{key[0]:15s} {key[1]} {key[2]:14s} train threads={key[4]} params={runs[0]['params']:>8s} cpu_s={c:6.3f} (min {lo:6.3f}) wall_s={w:6.3f} runs={len(runs)} last_loss={runs[0]['last_loss']}")

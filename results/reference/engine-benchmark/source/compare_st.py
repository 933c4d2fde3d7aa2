#!/usr/bin/env python3
"""Compare two safetensors files tensor by tensor (by name, bit for bit). Stdlib only."""
import json, struct, sys

def load(path):
    b = open(path, 'rb').read()
    n = struct.unpack('<Q', b[:8])[0]
    hdr = json.loads(b[8:8 + n])
    meta = hdr.pop('__metadata__', None)
    data = b[8 + n:]
    return {k: (v['dtype'], v['shape'], data[v['data_offsets'][0]:v['data_offsets'][1]]) for k, v in hdr.items()}, meta

a, ma = load(sys.argv[1]); b, mb = load(sys.argv[2])
same = [k for k in a if k in b and a[k] == b[k]]
diff = [k for k in a if k in b and a[k] != b[k]]
only = sorted(set(a) ^ set(b))
print(f"{len(a)} vs {len(b)} tensors: {len(same)} bit-identical, {len(diff)} different, {len(only)} unmatched names"
      + (f"; metadata differs" if ma != mb else ""))
if diff:
    import array
    worst = 0.0
    for k in diff:
        x = array.array('f', a[k][2]); y = array.array('f', b[k][2])
        worst = max(worst, max(abs(p - q) for p, q in zip(x, y)))
    print("  e.g.", diff[:3], f"max abs diff {worst:.3g}")
if only: print("  unmatched e.g.", only[:4])

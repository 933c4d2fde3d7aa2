#!/usr/bin/env bash
# Installs the example policy server's own environment into DIR (openpi-client pins numpy < 2, so it
# cannot share the harness's numpy 2). Use it with PYTHONPATH=DIR python3 serve_policy.py ...
set -euo pipefail
dir="${1:?usage: setup_server_env.sh DIR}"
python="${PYTHON:-python3}"
if [ -f "$dir/.complete" ]; then exit 0; fi
tmp="$dir.partial.$$"
rm -rf "$tmp"
"$python" -m pip install --quiet --disable-pip-version-check --no-deps --target "$tmp" \
  openpi-client==0.1.2 msgpack==1.1.1 websockets==15.0.1 numpy==1.26.4
touch "$tmp/.complete"
mkdir -p "$(dirname "$dir")"
mv -T "$tmp" "$dir" 2>/dev/null || rm -rf "$tmp"

#!/usr/bin/env bash
# Installs the reader of `harness repair-data`'s shards into DIR: Hugging Face's safetensors package (its
# numpy loader, safetensors.numpy.load_file) with numpy. Separate from the harness's embedded environment, so
# the test reads the files as a training machine would. Use it with PYTHONPATH=DIR python3 check_shards.py ...
set -euo pipefail
dir="${1:?usage: setup_reader_env.sh DIR}"
python="${PYTHON:-python3}"
if [ -f "$dir/.complete" ]; then exit 0; fi
tmp="$dir.partial.$$"
rm -rf "$tmp"
"$python" -m pip install --quiet --disable-pip-version-check --no-deps --target "$tmp" \
  safetensors==0.8.0 numpy==2.4.6
touch "$tmp/.complete"
mkdir -p "$(dirname "$dir")"
mv -T "$tmp" "$dir" 2>/dev/null || rm -rf "$tmp"

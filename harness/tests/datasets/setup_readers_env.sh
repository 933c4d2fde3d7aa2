#!/usr/bin/env bash
# Installs the dataset readers' own environment into DIR: zarr-python 2.18 with numcodecs (what 3DFA's
# loader imports: zarr.storage.DirectoryStore, zarr.LRUStoreCache) and pyarrow (LeRobot's parquet), with
# numpy. Separate from the harness's embedded environment, so the tests read the files as a training
# machine would. Use it with PYTHONPATH=DIR python3 check_*.py ...
set -euo pipefail
dir="${1:?usage: setup_readers_env.sh DIR}"
python="${PYTHON:-python3}"
if [ -f "$dir/.complete" ]; then exit 0; fi
tmp="$dir.partial.$$"
rm -rf "$tmp"
"$python" -m pip install --quiet --disable-pip-version-check --no-deps --target "$tmp" \
  zarr==2.18.7 numcodecs==0.15.2 asciitree==1.0.0 fasteners==0.20 deprecated==1.3.1 wrapt==2.5.2 \
  pyarrow==22.0.0 numpy==2.4.6
touch "$tmp/.complete"
mkdir -p "$(dirname "$dir")"
mv -T "$tmp" "$dir" 2>/dev/null || rm -rf "$tmp"

#!/usr/bin/env bash
# Regenerates tests/app-meshes/*.json: Origami Simulator's own mesh of every SVG in
# ../shared/patterns/origami-simulator, dumped by the app itself in headless Chromium
# (../shared/tools/os-versus/run.js dump --steps 0). Run from the repository root after
# `bash ../shared/tools/os-versus/setup.sh` (once). About 2 minutes. Also the app's states of
# huffmanWaterbomb.svg and honeycombKiri.svg after 3,000 steps at 100 % (NAME_p100_3000.json).
set -euo pipefail
here=tests/app-meshes
app=../shared/tools/os-versus
dumps=$(mktemp -d)
port=8797
python3 -m http.server --bind 127.0.0.1 "$port" --directory "$app/app" >/dev/null 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true; rm -rf "$dumps"' EXIT
sleep 1
for f in ../shared/patterns/origami-simulator/*/*.svg; do
  # One file a run: a file the driver cannot pass to the app stops only its own run.
  PORT=$port NODE_PATH=~/.cache/os-versus/node_modules timeout 120 \
    node "$app/run.js" dump --only "file:$f" --percents 1 --steps 0 --outdir "$dumps" \
    >/dev/null 2>&1 || echo "no dump: $f" >&2
done
python3 "$here/extract.py" "$dumps" "$here"
# The app's states after 3,000 steps at 100 %, the defaults: the Huffman waterbomb and the
# honeycomb kirigami.
for f in Tessellations/huffmanWaterbomb.svg Kirigami/honeycombKiri.svg; do
  rm -rf "$dumps"/*
  PORT=$port NODE_PATH=~/.cache/os-versus/node_modules timeout 300 node "$app/run.js" dump \
    --only "file:../shared/patterns/origami-simulator/$f" \
    --percents 1 --steps 3000 --chunk 1000 --outdir "$dumps" >/dev/null
  python3 "$here/extract.py" "$dumps" "$here"
done

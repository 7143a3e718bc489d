#!/usr/bin/env bash
# The .glb files `origami animate` writes, checked by the Khronos glTF-Validator.
#
#   tests/gltf/check.sh [ORIGAMI_BINARY]     (default: target/debug/origami)
#
# Installs node and npm (Debian) when missing and gltf-validator (npm, pinned) into a
# temporary folder, animates the embedded Miura-ori and two of the shared patterns (explicit
# and implicit, percent range and fold stages), and validates each .glb: any error fails.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$(realpath "${1:-$root/target/debug/origami}")
[ -x "$bin" ] || { echo "check.sh: no $bin: build it first (cargo build -p viewer)" >&2; exit 1; }
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
fi
t=$(mktemp -d /tmp/origami-gltf.XXXXXX)
trap 'rm -rf "$t"' EXIT
(cd "$t" && npm install --silent --no-audit --no-fund --no-save gltf-validator@2.0.0-dev.3.10 >/dev/null)
shared="$root/../shared/patterns/origami-simulator"
"$bin" animate --frames 12 --solver cpu --out "$t/miura.glb"
"$bin" animate "$shared/Bases/birdBase.svg" --frames 8 --from 0 --to 80 --solver cpu --out "$t/bird.glb"
"$bin" animate "$shared/Bases/squareBase.svg" --frames 6 --method implicit --out "$t/square.glb"
cp "$root/tests/gltf/validate.js" "$t/"
cd "$t" && node validate.js miura.glb bird.glb square.glb

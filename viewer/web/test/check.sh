#!/usr/bin/env bash
# The web page's test: builds the site (viewer/web/build.sh, into SITE, default
# target/web/site), installs Debian's Chromium where it is missing and playwright-core from
# npm into a temporary folder (no browser download: it drives /usr/bin/chromium), and runs
# test/page.mjs twice: WebGL2 with the CPU solver, WebGPU with the GPU solver.
#
#   bash viewer/web/test/check.sh [SITE]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
site="${1:-$root/target/web/site}"

t0=$(date +%s)
bash "$here/../build.sh" "$site"
t1=$(date +%s)
echo "check.sh: site built in $((t1 - t0)) s" >&2

if ! command -v /usr/bin/chromium >/dev/null 2>&1; then
  echo "check.sh: installing chromium" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends chromium >/dev/null
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cp "$here/page.mjs" "$tmp/"
(cd "$tmp" && npm init -y >/dev/null && npm install --silent --no-audit --no-fund playwright-core@1.66.1 >/dev/null)
for mode in webgl2 webgpu; do
  echo "check.sh: the page on $mode" >&2
  timeout 300 node "$tmp/page.mjs" "$site" "$mode"
done
echo "check.sh: the page passed on WebGL2 and WebGPU in $(($(date +%s) - t1)) s" >&2

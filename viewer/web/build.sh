#!/usr/bin/env bash
# Builds the web page into DIR (index.html at its root): the viewer's crates for
# wasm32-unknown-unknown with Debian's rustc-web (no wasm32 target comes through rustup here)
# and the JavaScript glue by wasm-bindgen-cli. Installs what it needs (Debian packages,
# wasm-bindgen-cli into ~/.cargo/bin) on the first run.
#
#   bash viewer/web/build.sh DIR
#
# The native workspace is untouched: the page is its own workspace (viewer/web/Cargo.toml,
# with its own Cargo.lock), built into target/web.
set -euo pipefail
out="${1:?usage: viewer/web/build.sh DIR}"
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"

# The Debian packages' versions are pinned: a rustc-web update changes the standard library's
# sources that -Zbuild-std compiles.
RUSTC_WEB=1.96.0+dfsg1-1~deb12u2
LLD=1:22.1.8-1~deb12u1
# Must equal the wasm-bindgen crate in viewer/web/Cargo.lock (pinned in Cargo.toml).
WASM_BINDGEN=0.2.130

need=()
[ -x /usr/bin/rustc ] && /usr/bin/rustc --version 2>/dev/null | grep -q "^rustc 1.96.0" \
  && [ -d /usr/lib/rustlib/src/rust/library ] || need+=("rustc-web=$RUSTC_WEB" "cargo-web=$RUSTC_WEB" "rust-web-src=$RUSTC_WEB" "rust-web-llvm=$RUSTC_WEB")
command -v rust-lld >/dev/null || need+=("lld-22=$LLD")
if [ ${#need[@]} -gt 0 ]; then
  echo "build.sh: installing ${need[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi

# wasm-bindgen-cli with the rustup toolchain; built at opt-level 1 without LTO (about 2
# minutes on two cores instead of 14: it runs once per build, on a few megabytes).
bindgen="${CARGO_HOME:-$HOME/.cargo}/bin/wasm-bindgen"
if ! "$bindgen" --version 2>/dev/null | grep -qx "wasm-bindgen $WASM_BINDGEN"; then
  echo "build.sh: installing wasm-bindgen-cli $WASM_BINDGEN" >&2
  CARGO_PROFILE_RELEASE_OPT_LEVEL=1 CARGO_PROFILE_RELEASE_LTO=false \
    CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16 CARGO_PROFILE_RELEASE_DEBUG=false \
    cargo install -q wasm-bindgen-cli --version "=$WASM_BINDGEN" --no-default-features --force
fi

# The page: the standard library rebuilt for wasm32 by Debian's toolchain (RUSTC_BOOTSTRAP
# allows -Zbuild-std on a stable compiler).
(
  cd "$here"
  PATH=/usr/bin:$PATH RUSTC_BOOTSTRAP=1 \
    CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_LINKER=rust-lld \
    CARGO_TARGET_DIR="$root/target/web" \
    cargo build --locked --release --target wasm32-unknown-unknown -Zbuild-std=std,panic_abort
)
wasm="$root/target/web/wasm32-unknown-unknown/release/origami_web.wasm"
mkdir -p "$out"
"$bindgen" --target web --no-typescript --out-dir "$out" "$wasm"
# No wasm-opt: Debian's binaryen (108) breaks the externref table that wasm-bindgen 0.2.130
# emits ("WebAssembly.Table.set(): Argument 1 is invalid for table" at start-up), for 28 %
# off the size.
cp "$here/index.html" "$out/index.html"
echo "build.sh: wrote $out ($(du -h "$out/origami_web_bg.wasm" | cut -f1) of wasm, $(gzip -9c "$out/origami_web_bg.wasm" | wc -c) bytes gzipped)" >&2

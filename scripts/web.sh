#!/usr/bin/env bash
# The browser explorer: build its static files, or serve them.
#   scripts/web.sh build          -> web/dist (index.html, worker.js, pkg/)
#   scripts/web.sh serve [PORT]   -> builds if needed, serves web/dist on 127.0.0.1:PORT (8080)
# Any static server hosts web/dist; it needs no special headers (no
# SharedArrayBuffer), only `application/wasm` for .wasm files.
set -euo pipefail
cd "$(dirname "$0")/.."
dist=web/dist

# wasm-bindgen-cli must be the version of the wasm-bindgen crate in Cargo.lock.
bindgen_version() {
  awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock
}

build() {
  rustup target add wasm32-unknown-unknown >/dev/null 2>&1 || true
  local want have
  want=$(bindgen_version)
  have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
  if [ "$have" != "$want" ]; then
    echo "installing wasm-bindgen-cli $want (found: ${have:-none})"
    cargo install wasm-bindgen-cli --version "$want"
  fi
  cargo build --release -p basins-web --target wasm32-unknown-unknown
  rm -rf "$dist"
  mkdir -p "$dist/pkg"
  wasm-bindgen --target web --no-typescript --out-dir "$dist/pkg" \
    target/wasm32-unknown-unknown/release/basins_web.wasm
  cp web/static/index.html web/static/worker.js "$dist/"
  echo "built $dist:"
  ( cd "$dist" && find . -type f -printf '%9s  %p\n' | sort -k2 )
  local raw gz
  raw=$(cat "$dist/pkg/basins_web_bg.wasm" "$dist/pkg/basins_web.js" "$dist/index.html" "$dist/worker.js" | wc -c)
  gz=$(cat "$dist/pkg/basins_web_bg.wasm" | gzip -9 | wc -c)
  echo "download: $raw bytes; the wasm gzip -9: $gz bytes"
}

case "${1:-}" in
  build) build ;;
  serve)
    port="${2:-8080}"
    [ -f "$dist/pkg/basins_web_bg.wasm" ] || build
    echo "serving $dist on http://127.0.0.1:$port/"
    exec python3 -m http.server "$port" --bind 127.0.0.1 --directory "$dist"
    ;;
  *) echo "usage: scripts/web.sh build | serve [PORT]" >&2; exit 2 ;;
esac

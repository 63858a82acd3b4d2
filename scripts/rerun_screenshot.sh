#!/usr/bin/env bash
# A screenshot of the rerun web viewer showing a recording, without a screen: the viewer served by
# `rerun --web-viewer`, rendered by headless Chromium (WebGL on SwiftShader), captured by playwright-core.
#
#   scripts/rerun_screenshot.sh RECORDING.rrd OUT.png [WAIT_MS] [TIMELINE_SEQUENCE]
#
# Needs Debian's chromium (apt-get install chromium) and Node.js; playwright-core is installed from npm
# into .cache/ on first use. The native viewer also starts under Xvfb here (llvmpipe Vulkan), but its
# window reads back black, so the web viewer is used.
set -euo pipefail
rrd=${1:?recording .rrd}; out=${2:?output .png}; wait_ms=${3:-30000}
here=$(cd "$(dirname "$0")/.." && pwd)
rerun=${RERUN:-$here/.venv/bin/rerun}
command -v chromium >/dev/null || { echo "needs chromium: apt-get install chromium" >&2; exit 2; }
cache=$here/.cache/rerun-screenshot
if [ ! -d "$cache/node_modules/playwright-core" ]; then
  mkdir -p "$cache" && (cd "$cache" && npm install --silent playwright-core@1.64.1 >/dev/null)
fi
port_web=$((20000 + RANDOM % 10000)); port_grpc=$((port_web + 1))
"$rerun" --web-viewer --web-viewer-port "$port_web" --port "$port_grpc" "$rrd" >/dev/null 2>&1 &
pid=$!
# the rerun entry point starts the viewer binary as a child: stop both
trap 'pkill -P $pid 2>/dev/null || true; kill $pid 2>/dev/null || true; pkill -f "web-viewer-port $port_web" || true' EXIT
sleep 5
url="http://127.0.0.1:$port_web?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A$port_grpc%2Fproxy&renderer=webgl"
NODE_PATH=$cache/node_modules node "$here/scripts/rerun_screenshot.js" "$url" "$out" "$wait_ms"
echo "wrote $out"

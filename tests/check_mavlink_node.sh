#!/usr/bin/env bash
# The mavlink_node_decode test: swba_mavlink_capture runs the loop with the MAVLink output
# on, node-mavlink decodes what it captured (tests/mavlink_decode.cjs).
#   check_mavlink_node.sh CAPTURE_TOOL NODE_PREFIX OUT_DIR
# Exit 77 (ctest: skipped) when node or node-mavlink is not installed
# (tools/install_deps.sh node BUILD_DIR installs it into BUILD_DIR/node).
set -euo pipefail
capture=$1 prefix=$2 out=$3
here=$(cd "$(dirname "$0")" && pwd)
if ! command -v node > /dev/null; then
  echo "SWBA-SKIP: node not found (apt-get install nodejs; then tools/install_deps.sh node BUILD_DIR)"
  exit 77
fi
if [ ! -f "$prefix/node_modules/node-mavlink/package.json" ]; then
  echo "SWBA-SKIP: node-mavlink not installed in $prefix (tools/install_deps.sh node BUILD_DIR)"
  exit 77
fi
rm -rf "$out"
mkdir -p "$out"
"$capture" "$out" 400
node "$here/mavlink_decode.cjs" "$prefix" "$out"

#!/usr/bin/env bash
# A live run's record.mcap read by the reference readers: `tribo up` for a few seconds, then check_mcap.mjs (the
# readers from the npm registry, installed into the build directory: no download at build time, none committed).
#   mcap_live.sh BUILD_DIR
set -euo pipefail
build=$1
here=$(cd "$(dirname "$0")" && pwd)
tools="$build/node_tools"
mkdir -p "$tools"
if [[ ! -d "$tools/node_modules/@mcap/core" || ! -d "$tools/node_modules/@foxglove/omgidl-serialization" ]]; then
  npm install --prefix "$tools" --no-audit --no-fund --loglevel=error \
    @mcap/core@2 @foxglove/omgidl-parser@1 @foxglove/omgidl-serialization@1 > "$tools/npm.log" 2>&1 ||
    { echo "npm install failed: see $tools/npm.log" >&2; exit 1; }
fi
cp "$here/check_mcap.mjs" "$tools/"  # beside its node_modules, where node resolves the imports
run=$(mktemp -d /tmp/tribo_mcap_XXXXXX)
"$build/tribo" up --duration 4 --out "$run/run" --raw-topics --set run.domain_id=$((100 + $$ % 30)) \
  --set controller.plant_loss=resume > "$run/up.log" 2>&1 || { echo "tribo up failed: see $run/up.log" >&2; exit 1; }
node "$tools/check_mcap.mjs" "$run/run"
rm -rf "$run"

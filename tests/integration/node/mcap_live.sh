#!/usr/bin/env bash
# A live run's record.mcap read by the reference readers: `tribo up` for a few seconds, then check_mcap.mjs, and
# check_layout.mjs: the shipped Foxglove layout (config/foxglove-layout.json) plots that record.
#   mcap_live.sh BUILD_DIR
set -euo pipefail
build=$1
source "$(dirname "$0")/npm_tools.sh" "$build"
run=$(mktemp -d /tmp/tribo_mcap_XXXXXX)
"$build/tribo" up --duration 4 --out "$run/run" --raw-topics --set run.domain_id=$((100 + $$ % 30)) \
  --set controller.plant_loss=resume --set controller.observer_input=applied > "$run/up.log" 2>&1 || { echo "tribo up failed: see $run/up.log" >&2; exit 1; }
node "$tools/check_mcap.mjs" "$run/run"
node "$tools/check_layout.mjs" "$run/run" "$(dirname "$0")/../../../config/foxglove-layout.json"
rm -rf "$run"

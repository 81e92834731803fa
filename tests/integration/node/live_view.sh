#!/usr/bin/env bash
# The live view during a run: `tribo up` with the monitor's Foxglove WebSocket server on a port of this test, the
# reference client and the bad clients of check_live.mjs against it, then what the good client decoded compared
# with record.csv (the same ticks, the same c^) and the record checked whole.
#   live_view.sh BUILD_DIR
set -euo pipefail
build=$1
source "$(dirname "$0")/npm_tools.sh" "$build"
run=$(mktemp -d /tmp/tribo_live_view_XXXXXX)
port=$((18765 + $$ % 100))
"$build/tribo" up --duration 8 --out "$run/run" --raw-topics --set run.domain_id=$((130 + $$ % 20)) \
  --set run.foxglove_port=$port --set controller.plant_loss=resume --set controller.observer_input=applied > "$run/up.log" 2>&1 &
up=$!
node "$tools/check_live.mjs" "$port" 5 "$run/live.json" || { echo "the clients failed: see $run" >&2; kill $up; exit 1; }
wait $up || { echo "tribo up failed: see $run/up.log" >&2; exit 1; }
node "$tools/compare_live.mjs" "$run/live.json" "$run/run" "$run/up.log"
[[ -n "${TRIBO_KEEP:-}" ]] || rm -rf "$run"

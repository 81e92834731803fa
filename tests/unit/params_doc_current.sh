#!/usr/bin/env bash
# docs/parameters.md holds the table `tribo params` prints (scripts/docs-params writes it).
set -euo pipefail
tribo="$1"; doc="$2"
if ! diff <(grep '^|' "$doc") <("$tribo" params | grep '^|') > /dev/null; then
  echo "docs/parameters.md is stale: run scripts/docs-params" >&2
  diff <(grep '^|' "$doc") <("$tribo" params | grep '^|') >&2 || true
  exit 1
fi

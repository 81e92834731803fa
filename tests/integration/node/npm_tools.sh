# Sourced by the Node tests: the reference clients from the npm registry, installed once into BUILD/node_tools
# (no download at build time, nothing committed), and this directory's scripts copied beside them, where node
# resolves their imports. Sets $tools.
tools="$1/node_tools"
mkdir -p "$tools"
if [[ ! -d "$tools/node_modules/@mcap/core" || ! -d "$tools/node_modules/@foxglove/ws-protocol" ]]; then
  npm install --prefix "$tools" --no-audit --no-fund --loglevel=error @mcap/core@2 @foxglove/omgidl-parser@1 \
    @foxglove/omgidl-serialization@1 @foxglove/ws-protocol@0 ws@8 > "$tools/npm.log" 2>&1 ||
    { echo "npm install failed: see $tools/npm.log" >&2; exit 1; }
fi
cp "$(dirname "${BASH_SOURCE[0]}")"/*.mjs "$tools/"

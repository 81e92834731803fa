#!/usr/bin/env bash
# Checks the Debian package built by scripts/package:
#   1. lintian: no error (warnings are printed; docs/install.md explains any that remain), and, pedantic, no
#      hardening tag and no unstripped binary or unneeded section (the build's dpkg-buildflags, the install's strip);
#   2. systemd-analyze verify of its units (it exits 0 on some errors, so any line it prints fails the check);
#   3. the loop from the package's files alone: extracted into a scratch root (dpkg-deb -x), started from a scratch
#      working directory with a bare environment and (as root) the checkout hidden under an empty tmpfs; the record
#      must show the controller driving the plant, and every process must have loaded its QoS from the extracted
#      share directory;
#   4. as root, where tribo is not installed already: dpkg -i, the service user and its directories (keys readable
#      by it alone), the plant-sim run as that user with the units' limits (SCHED_FIFO and locked memory), and
#      dpkg --purge.
# Usage: tests/package/check.sh build/tribo_<version>_amd64.deb
set -euo pipefail
deb=$(realpath "$1")
work=$(mktemp -d /tmp/tribo-package.XXXXXX)
trap 'rm -rf "$work"' EXIT
fail() { echo "package check FAILED: $*" >&2; exit 1; }

echo "== lintian"
lintian --fail-on error "$deb" 2>&1 | grep -v "running with root privileges" || true
lintian --fail-on error "$deb" > /dev/null 2>&1 || fail "lintian reports errors (above)"
echo "== lintian --pedantic: the binaries hardened and stripped as Debian's own"
tags=$(lintian --pedantic -I "$deb" 2>&1 | grep -E "hardening-|binary-has-unneeded-section|unstripped-binary" || true)
[ -z "$tags" ] || fail "lintian: $tags"

echo "== extract into $work/root"
dpkg-deb -x "$deb" "$work/root"
root="$work/root"

echo "== systemd-analyze verify (units with the extracted root's paths)"
mkdir "$work/units"
for unit in "$root"/usr/lib/systemd/system/*.service; do
  sed "s|/usr/bin/|$root/usr/bin/|g" "$unit" > "$work/units/$(basename "$unit")"
done
verify=$(MANPATH="$root/usr/share/man" systemd-analyze verify "$work"/units/*.service 2>&1) || fail "verify: $verify"
[ -z "$verify" ] || fail "systemd-analyze verify printed: $verify"
echo "5 units verified: $(ls "$work/units" | tr '\n' ' ')"

echo "== the loop from the extracted package alone"
mkdir "$work/cwd"
domain=$((100 + $$ % 50))
up=(env -i PATH=/usr/bin:/bin HOME="$work" "$root/usr/bin/tribo" up --duration 4 --out "$work/run"
    --set run.domain_id=$domain --set controller.plant_loss=resume)
checkout=$(cd "$(dirname "$0")/../.." && pwd)
if [ "$(id -u)" -eq 0 ] && unshare --mount true 2> /dev/null; then
  # The checkout hidden under an empty tmpfs in a mount namespace of its own: nothing of it can be read.
  (cd "$work/cwd" && unshare --mount sh -c 'mount -t tmpfs tribo-hidden "$0" && exec "$@"' "$checkout" "${up[@]}" \
     > "$work/up.log" 2>&1) || { cat "$work/up.log"; fail "tribo up"; }
  hidden=" with the checkout $checkout hidden"
else
  (cd "$work/cwd" && "${up[@]}" > "$work/up.log" 2>&1) || { cat "$work/up.log"; fail "tribo up"; }
  hidden=""
fi
qos_lines=$(grep -c "QoS profiles from $root/usr/share/tribo/qos.xml" "$work/up.log" || true)
other_qos=$(grep "QoS profiles from" "$work/up.log" | grep -vc "from $root/usr/share/tribo/" || true)
[ "$qos_lines" -ge 3 ] && [ "$other_qos" -eq 0 ] || { cat "$work/up.log"; fail "QoS not from the extracted share directory"; }
[ -f "$work/run/record.csv" ] || fail "no record.csv"
state_col=$(head -1 "$work/run/record.csv" | tr ',' '\n' | grep -n '^controller_state$' | cut -d: -f1)
active=$(awk -F, -v c="$state_col" 'NR > 1 && $c == "active"' "$work/run/record.csv" | wc -l)
[ "$active" -ge 1000 ] || fail "only $active cycles drove the plant in 4 s (record: $work/run)"
echo "tribo up from $root/usr/bin$hidden: $active cycles driven, QoS from the extracted share directory ($qos_lines processes)"

if [ "$(id -u)" -ne 0 ] || dpkg-query -W -f='${Status}' tribo 2>/dev/null | grep -q "install ok installed"; then
  echo "== install check skipped (not root, or tribo is installed already and is left alone)"
  exit 0
fi
launchers=()
echo "== dpkg -i, the service user, the plant-sim as that user with the units' limits, dpkg --purge"
trap 'dpkg --purge tribo > /dev/null 2>&1 || true; rm -rf "$work"' EXIT
dpkg -i "$deb" > "$work/dpkg.log" 2>&1 || { cat "$work/dpkg.log"; fail "dpkg -i"; }
id tribo > /dev/null || fail "no tribo user after install"
[ "$(stat -c '%U %a' /etc/tribo/keys)" = "tribo 700" ] || fail "/etc/tribo/keys: $(stat -c '%U %a' /etc/tribo/keys)"
[ "$(stat -c '%U' /var/lib/tribo)" = "tribo" ] || fail "/var/lib/tribo is not the tribo user's"
verify=$(systemd-analyze verify /usr/lib/systemd/system/tribo-*.service 2>&1) || fail "verify installed: $verify"
[ -z "$verify" ] || fail "systemd-analyze verify (installed) printed: $verify"
# The units grant real time two ways: raised limits (LimitRTPRIO=, LimitMEMLOCK=) and two ambient capabilities.
# Each is tried as systemd would apply it, where this root can (raising a hard limit needs CAP_SYS_RESOURCE).
unit=/usr/lib/systemd/system/tribo-plant-sim.service
rtprio=$(sed -n 's/^LimitRTPRIO=//p' $unit)
caps=$(sed -n 's/^AmbientCapabilities=//p' $unit | tr 'A-Z' 'a-z' | sed 's/cap_/+/g; s/ /,/g')
if prlimit --rtprio="$rtprio:$rtprio" --memlock=unlimited:unlimited true 2> /dev/null; then
  launchers+=("prlimit --rtprio=$rtprio:$rtprio --memlock=unlimited:unlimited runuser -u tribo --")
else
  echo "(LimitRTPRIO= not tried: this root cannot raise a hard limit)"
fi
launchers+=("setpriv --reuid=tribo --regid=tribo --init-groups --inh-caps=$caps --ambient-caps=$caps")
for launcher in "${launchers[@]}"; do
  (cd /var/lib/tribo && $launcher tribo-plant-sim --duration 1 --set run.domain_id=$domain > "$work/plant.log" 2>&1) ||
    { cat "$work/plant.log"; fail "plant-sim as tribo ($launcher)"; }
  grep -q "SCHED_FIFO on (priority $rtprio), CPU 1, memory locked" "$work/plant.log" ||
    { cat "$work/plant.log"; fail "as tribo ($launcher): no SCHED_FIFO and locked memory"; }
  echo "as the tribo user ($launcher): SCHED_FIFO $rtprio and locked memory"
done
dpkg --purge tribo > /dev/null 2>&1 || fail "dpkg --purge"
[ ! -e /usr/bin/tribo ] || fail "/usr/bin/tribo left after purge"
echo "installed, ran as tribo with SCHED_FIFO and locked memory, purged"

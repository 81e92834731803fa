#!/usr/bin/env bash
# The layers of the design, checked over the sources (the link rules are checked over the CMake targets at
# configure time: CMakeLists.txt, tribo_forbid). Each rule prints the includes that break it.
set -euo pipefail
root=${1:?source dir}
cd "$root"
failed=0
rule() {  # rule "what must hold" 'include regex' files...
  local what=$1 pattern=$2
  shift 2
  if grep -nE "#include *[<\"]($pattern)" "$@"; then
    echo "broken: $what (above)" >&2
    failed=1
  else
    echo "holds: $what"
  fi
}
only() {  # only "what must hold" 'the tribo includes allowed, regex' files...
  local what=$1 allowed=$2
  shift 2
  if grep -nE '#include *[<"]tribo/' "$@" | grep -vE "#include *[<\"]($allowed)"; then
    echo "broken: $what (above)" >&2
    failed=1
  else
    echo "holds: $what"
  fi
}
mapfile -t transport < <(find dds -name '*.hpp' -o -name '*.cpp')
mapfile -t monitor < <(find monitor -name '*.hpp' -o -name '*.cpp'; echo apps/monitor_main.cpp)
mapfile -t bridge < <(find drive -name '*.hpp' -o -name '*.cpp' | grep -v virtual_drive; echo apps/bridge_main.cpp)
mapfile -t core < <(find common guard params controller plant_sim drive calibrate monitor sim \
                      \( -name '*.hpp' -o -name '*.cpp' \) ! -path 'controller/node/*' ! -path 'monitor/node/*')
rule "the transport (dds/) includes no domain code" 'tribo/(control|plant|monitor|calibrate|drive|adapters|sim)/' \
  "${transport[@]}"
rule "the monitor includes nothing of the control loop or the plant" 'tribo/(control|plant|adapters)/' "${monitor[@]}"
rule "the drive bridge includes no table model (only tribo-virtual-drive does)" \
  'tribo/plant/(table_model|emulator|config)\.hpp' "${bridge[@]}"
rule "the control core, the table model, the drive, the calibration and the report include no middleware" \
  '(fastdds|fastrtps|fastcdr)/|tribo(PubSubTypes)?\.h|tribo/(dds|adapters)/' "${core[@]}"
mapfile -t params < <(find params -name '*.hpp' -o -name '*.cpp')
only "the registry (params/) includes the modules' parameter sections, none of their processes or adapters" \
  'tribo/(common|params)/|tribo/[a-z]+/params\.hpp|tribo/control/trajectory\.hpp' "${params[@]}"
mapfile -t plant < <(find plant_sim guard -name '*.hpp' -o -name '*.cpp')
rule "the table model and the command guard include nothing of the control core" 'tribo/control/' "${plant[@]}"
mapfile -t controller_node < <(find controller/node -name '*.hpp' -o -name '*.cpp'; echo apps/controller_main.cpp)
rule "the controller process (controller/node: the core on DDS) includes no table model or plant adapter" \
  'tribo/(plant|adapters|sim)/' "${controller_node[@]}"
rule "tribo calibrate's procedure sees only the plant interface (tools/calibrate_plant.cpp picks the backend)" \
  'tribo/(plant|adapters|dds|control|sim)/|(fastdds|fastrtps|fastcdr)/' \
  tools/calibrate.hpp tools/calibrate.cpp tools/calibrate_output.hpp tools/calibrate_output.cpp tools/calibrate_plant.hpp
exit $failed

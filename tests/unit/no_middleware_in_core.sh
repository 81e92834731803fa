#!/usr/bin/env bash
# The control math and the table model must not see the middleware (STYLE.md, point 1).
set -euo pipefail
root=${1:?source dir}
cd "$root"
core=(common controller/include controller/src/observer.cpp controller/src/axis_controller.cpp
      controller/src/config.cpp controller/src/plant_supervisor.cpp plant_sim/include plant_sim/src/table_model.cpp
      plant_sim/src/emulator.cpp plant_sim/src/command_guard.cpp plant_sim/src/config.cpp drive/include
      drive/src/cia402.cpp drive/src/canopen.cpp drive/src/transport.cpp drive/src/virtual_drive.cpp
      drive/src/drive_master.cpp drive/src/pdo.cpp calibrate)
if grep -rnE '#include *[<"](fastdds|fastrtps|fastcdr)/|#include *[<"]tribo(PubSubTypes)?\.h' "${core[@]}"; then
  echo "middleware headers found in the control core (above)" >&2
  exit 1
fi
echo "control core includes no middleware header"

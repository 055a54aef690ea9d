#!/usr/bin/env bash
# Sensor figures of the simulator beside the real development frames (docs/realism.md): for
# every LiDAR model, bags simulated on three test-split seeds (1 s each, 10 labelled frames)
# at the mounting of the real frames of that sensor, then `itx eval --bags` on them and on
# data/real/bags/* (scripts/real_data.sh), all judged in the 90° front view the KITTI labels
# cover. The figures are the "Sensor:" blocks of the output.
#
# Usage: scripts/realism.sh [OUT]   (OUT: where the simulated bags go, default target/realism)
# ITX names the binary (default target/release/itx).
set -euo pipefail
cd "$(dirname "$0")/.."
itx=${ITX:-target/release/itx}
out=${1:-target/realism}
[[ -x "$itx" ]] || { echo "$itx is not an executable; build it or set ITX" >&2; exit 2; }

# model, height of the cloud's origin above the road [m] (KITTI's HDL-64E at 1.73 m, the
# others at the simulator's 1.84 m) and world: `splits` as the simulator's splits, `roadside`
# with hedges, walls and fences, and foliage, fences and windows that rays enter
# (`itx simulate --roadside --see-through`).
sensors="hdl32e:1.84:splits hdl32e:1.84:roadside hdl64e:1.73:splits hdl64e:1.73:roadside
  vlp32c:1.84:splits vlp16:1.84:splits os1_64:1.84:splits os1_128:1.84:splits pandar40p:1.84:splits"
sources=()
for entry in $sensors; do
  IFS=: read -r model height world <<<"$entry"
  name="sim_$model"
  flags=()
  [[ $world == roadside ]] && { name+="_roadside"; flags=(--roadside --see-through); }
  mkdir -p "$out/$name"
  for seed in 20001 20002 20003; do
    bag="$out/$name/seed_$seed"
    [[ -e "$bag/metadata.yaml" ]] || { rm -rf "$bag"; "$itx" simulate --seed "$seed" --duration 1s \
      --lidar "$model" --lidar-height-m "$height" "${flags[@]}" --out "$bag" >/dev/null; }
  done
  sources+=("$out/$name")
done
real=()
[[ -d data/real/bags ]] && real=(data/real/bags/*)
# Each source's heading and its "Sensor:" block (up to the blank line after it).
"$itx" eval --bags "${sources[@]}" "${real[@]}" --fov-deg 90 \
  | awk '/^## /{print; next} /^Sensor:/{on=1} on{print} on && /^$/{on=0}'

#!/usr/bin/env bash
# Every candidate tried for the default model on the OxIOD validation split, through `ronin evaluate`
# (ONNX models, the runtime's own code), written as runs/ship/candidates.md (a model-card section).
#   bash benchmarks/issue8_candidates.sh NEW_MODEL.onnx OLD_MODEL.onnx
# NEW: the device-heading ResNet (stage 3, heading dropout); OLD: the HACF ResNet the device-heading
# one replaced. Earlier stages' rows were computed the same way and renamed: s1_* on runs/dh_s1.onnx
# (runs/resnet_oxiod_dh/best.pt), s2_* on the stage-2 default of sessions 4-6
# (runs/resnet_oxiod_dh_ft/best.pt); drop2_auto on runs/resnet_oxiod_dh_drop/epoch_002.pt, mix_auto on
# runs/resnet_oxiod_sim_mix/epoch_001.pt (each exported with --stride 10). Every network row but
# fused_* is its own direction (--direction-span 0, as they were measured before session 8);
# fused_* is the default walking direction (device heading + the network's offset over 10 s).
set -euo pipefail
NEW=${1:-models/ronin_resnet.onnx}
OLD=${2:-runs/resnet_hacf_v1.onnx}
OX=../shared/oxiod
OUT=runs/ship
mkdir -p $OUT
run() {  # name, evaluate args...  (a result already there is kept: FORCE=1 recomputes)
  local name=$1; shift
  if [ -z "${FORCE:-}" ] && [ -f $OUT/cand_$name.json ]; then return; fi
  ronin evaluate --gt $OX --list $OX/splits/val.txt --no-heading -q --threads 1 --json $OUT/cand_$name.json "$@" > $OUT/cand_$name.txt
}
run hacf_device --model $OLD --orientation device --direction-span 0
run hacf_auto --model $OLD --direction-span 0
run dh_device --model $NEW --orientation device --direction-span 0
run dh_auto --model $NEW --direction-span 0
run fused_device --model $NEW --orientation device
run fused_auto --model $NEW
run pdr_device --method pdr --orientation device
run pdr_auto --method pdr
run dh_auto_sync --model $NEW --sync-gt --direction-span 0
run fused_auto_sync --model $NEW --sync-gt
run pdr_auto_sync --method pdr --sync-gt
python benchmarks/candidates_table.py $OUT > $OUT/candidates.md
cat $OUT/candidates.md

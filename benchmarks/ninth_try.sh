#!/usr/bin/env bash
# The placement mix's ninth try as its rule fixes it (models/notes/placement_mix.md, "Ninth try",
# committed before it trained): walkers from the fixed simulator, stage 1 (11 epochs at 3e-5 from
# the shipped stage 4b) -> its epoch 11 -> stage 2 (7 epochs at 3e-6) -> its epoch 7, exported as
# the default is and judged by benchmarks/placement_rule.py (swing and pocket gating, as the seventh).
# Resumable: a stage with all its epochs is not trained again; one cut off resumes from latest.pt.
#   bash benchmarks/ninth_try.sh [RULE_OUT_DIR]      (default runs/rule_s16)
set -euo pipefail
OUT=${1:-runs/rule_s16}
S1=runs/resnet_oxiod_dh_sim5g
S2=runs/resnet_oxiod_dh_sim5h
train() { nice -n 10 env OMP_NUM_THREADS=1 ronin train "$@"; }

stage() {  # run dir, its number of epochs, then the arguments that start it
  local run=$1 epochs=$2; shift 2
  local log=runs/logs/$(basename $run).log
  mkdir -p runs/logs
  if [[ ! -f $run/latest.pt ]]; then
    train "$@" 2>&1 | tee $log
  elif [[ ! -f $run/$(printf 'epoch_%03d.pt' $epochs) ]]; then
    echo "$run: resuming"
    train --resume $run/latest.pt 2>&1 | tee -a $log
  fi
  [[ -f $run/$(printf 'epoch_%03d.pt' $epochs) ]] || { echo "$run has no epoch $epochs"; exit 1; }
}

[[ -d runs/sim_all5g ]] || ronin simulate -o runs/sim_all5g --subjects 11 --minutes 30 --seed 17 --rate 100 -q
stage $S1 11 --config configs/resnet_oxiod_dh_sim5g.toml --init models/init/resnet_dh_speed15_fp16.pth
stage $S2 7 --config configs/resnet_oxiod_dh_sim5h.toml --init $S1/epoch_011.pt
mkdir -p $OUT
ronin export $S2/epoch_007.pt -o $OUT/sim5h.onnx --stride 10 --direction-span 10
# as the default is exported since session 16 (models/notes/face_down.md)
python -m ronin_export.heading_frame $OUT/sim5h.onnx device_heading_flip
python benchmarks/placement_rule.py --candidate $OUT/sim5h.onnx --out $OUT --lower-in swing,pocket || true
# reported, not gating
ronin evaluate --gt ../shared/oxiod --list benchmarks/oxiod_train_placements.txt --no-heading \
  --model $OUT/sim5h.onnx -q --json $OUT/trainpl_sim5h.json | tail -1
python benchmarks/absolute_direction_check.py --model resnet --model $OUT/sim5h.onnx \
  --root runs/sim_placements > $OUT/absolute_direction.txt

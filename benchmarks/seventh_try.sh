#!/usr/bin/env bash
# The placement mix's seventh try as its rule fixes it (models/notes/placement_mix.md, committed
# before it trained): stage 1 (90 min at 3e-5) -> its last complete epoch -> stage 2 (40 min at
# 3e-6) -> stage 2's last complete epoch, exported as the default is and judged by
# benchmarks/placement_rule.py with the bag not gating. Resumable: a stage whose log says it stopped
# at its limit is not trained again; a stage cut off (a session's end) resumes for the minutes it
# has left, counted from its start (runs/NAME.started) to its last epoch checkpoint.
#   bash benchmarks/seventh_try.sh [RULE_OUT_DIR]      (default runs/rule_s14)
set -euo pipefail
OUT=${1:-runs/rule_s14}
S1=runs/resnet_oxiod_dh_sim5e
S2=runs/resnet_oxiod_dh_sim5f
train() { nice -n 10 env OMP_NUM_THREADS=1 ronin train "$@"; }
last_epoch() { ls "$1"/epoch_*.pt 2>/dev/null | sort | tail -1; }

stage() {  # run dir, budget minutes, then the arguments that start it
  local run=$1 budget=$2; shift 2
  local log=runs/logs/$(basename $run).log started=$run.started
  mkdir -p runs/logs
  if [[ ! -f $run/latest.pt ]]; then
    date +%s > $started
    train "$@" 2>&1 | tee $log
  elif ! grep -q "stopped at the .*-minute limit" $log 2>/dev/null; then
    # cut off (a session's end): the minutes left are the budget less the time from the start
    # to its last epoch checkpoint (valid for one cut; after a second, count by hand)
    [[ -f $started ]] || { echo "$run was cut off and $started (its start, UNIX s) is missing"; exit 1; }
    local left
    left=$(python -c "import os,sys; print(max(0, int($budget - (os.path.getmtime(sys.argv[1]) - float(open(sys.argv[2]).read())) / 60)))" \
      "$(last_epoch $run)" $started)
    echo "$run: resuming for the $left minutes left of $budget"
    if [[ $left -gt 0 ]]; then
      train --resume $run/latest.pt --set optim.max_minutes=$left 2>&1 | tee -a $log
    fi
  fi
}

[[ -d runs/sim_all5c ]] || ronin simulate -o runs/sim_all5c --subjects 11 --minutes 30 --seed 17 --rate 100 -q
init=runs/resnet_oxiod_dh_speed15/best.pt
[[ -f $init ]] || init=models/init/resnet_dh_speed15_fp16.pth
stage $S1 90 --config configs/resnet_oxiod_dh_sim5e.toml --init $init
stage $S2 40 --config configs/resnet_oxiod_dh_sim5f.toml --init "$(last_epoch $S1)"
judged=$(last_epoch $S2)
echo "stage 1's last complete epoch: $(last_epoch $S1); judged: $judged"
mkdir -p $OUT
ronin export "$judged" -o $OUT/sim5f.onnx --stride 10 --direction-span 10
python benchmarks/placement_rule.py --candidate $OUT/sim5f.onnx --out $OUT --lower-in swing,pocket || true
# reported, not gating
ronin evaluate --gt ../shared/oxiod --list benchmarks/oxiod_train_placements.txt --no-heading \
  --model $OUT/sim5f.onnx -q --json $OUT/trainpl_sim5f.json | tail -1
python benchmarks/walking_speed_check.py --model resnet --model $OUT/sim5f.onnx \
  --list ../shared/oxiod/splits/val.txt > $OUT/gait_val_sim5f.txt

#!/usr/bin/env bash
# The paper's Table 2 (position) and Table 3 (body heading) on the simulated dataset, through the
# runtime (`ronin evaluate` on ONNX exports). Run from the repo root after:
#   ronin simulate -o runs/simdata --subjects 30 --minutes 180 --seed 0
#   ronin train --config configs/{resnet,lstm,tcn,heading}_sim.toml ...   (see runs/*_sim/train_command.txt)
#   bash benchmarks/simulated_tables.sh [velocity] [heading] [table]     (default: all three)
# Writes runs/sim_tables/*.json and models/notes/simulated_benchmark.md.
# HEADING=models/ronin_heading.onnx scores that model instead of exporting runs/heading_sim/best.pt.
set -euo pipefail
SIM=${SIM:-runs/simdata}
OUT=runs/sim_tables
DATA="SYNTHETIC: ronin simulate --subjects 30 --minutes 180 --seed 0 (train.txt)"
HEADING=${HEADING:-$OUT/ronin_heading_sim.onnx}
mkdir -p $OUT
for part in ${*:-velocity heading table}; do
  case $part in
    velocity)
      for arch in resnet lstm tcn; do
        ronin export runs/${arch}_sim/best.pt -o $OUT/ronin_${arch}_sim.onnx \
          --verify-on $SIM/$(head -n1 $SIM/val.txt) --training-data "$DATA" 2>&1 | tee $OUT/export_${arch}.txt
      done
      for list in test_seen test_unseen; do
        ronin evaluate --gt $SIM --list $SIM/$list.txt --method pdr --method ndi --no-heading -q \
          --json $OUT/table2_${list}_baselines.json | tee $OUT/table2_${list}_baselines.txt
        for arch in resnet lstm tcn; do
          ronin evaluate --gt $SIM --list $SIM/$list.txt --model $OUT/ronin_${arch}_sim.onnx --no-heading -q \
            --json $OUT/table2_${list}_${arch}.json | tee $OUT/table2_${list}_${arch}.txt
        done
      done ;;
    heading)
      if [ ! -e "$HEADING" ]; then
        ronin export runs/heading_sim/best.pt -o $HEADING --training-data "$DATA" 2>&1 | tee $OUT/export_heading.txt
      fi
      for list in test_seen test_unseen; do
        ronin evaluate --gt $SIM --list $SIM/$list.txt --method pdr --heading-model $HEADING -q \
          --json $OUT/table3_${list}.json | tee $OUT/table3_${list}.txt
      done ;;
    table)
      python benchmarks/sim_tables.py $OUT > models/notes/simulated_benchmark.md
      cat models/notes/simulated_benchmark.md ;;
    *) echo "unknown part $part (velocity, heading, table)" >&2; exit 2 ;;
  esac
done

#!/usr/bin/env bash
# The paper's Table 2 (position) and Table 3 (body heading) on the simulated dataset, through the
# runtime (`ronin evaluate` on ONNX exports). Run from the repo root after:
#   ronin simulate -o runs/simdata --subjects 30 --minutes 180 --seed 0
#   ronin train --config configs/{resnet,lstm,tcn,heading}_sim.toml ...   (see runs/*_sim/train_command.txt)
# Writes runs/sim_tables/*.json and models/notes/simulated_benchmark.md.
set -euo pipefail
SIM=${SIM:-runs/simdata}
OUT=runs/sim_tables
HEADING=${HEADING:-runs/sim_tables/ronin_heading_sim.onnx}
mkdir -p $OUT
for arch in resnet lstm tcn; do
  ronin export runs/${arch}_sim/best.pt -o $OUT/ronin_${arch}_sim.onnx --verify-on $SIM/$(head -n1 $SIM/val.txt) \
    --training-data "SYNTHETIC: ronin simulate --subjects 30 --minutes 180 --seed 0 (train.txt)" \
    2>&1 | tee $OUT/export_${arch}.txt
done
if [ ! -e "$HEADING" ]; then
  ronin export runs/heading_sim/best.pt -o $HEADING \
    --training-data "SYNTHETIC: ronin simulate --subjects 30 --minutes 180 --seed 0 (train.txt)" 2>&1 | tee $OUT/export_heading.txt
fi
for list in test_seen test_unseen; do
  ronin evaluate --gt $SIM --list $SIM/$list.txt --method pdr --method ndi --no-heading -q \
    --json $OUT/table2_${list}_baselines.json | tee $OUT/table2_${list}_baselines.txt
  for arch in resnet lstm tcn; do
    ronin evaluate --gt $SIM --list $SIM/$list.txt --model $OUT/ronin_${arch}_sim.onnx --no-heading -q \
      --json $OUT/table2_${list}_${arch}.json | tee $OUT/table2_${list}_${arch}.txt
  done
  ronin evaluate --gt $SIM --list $SIM/$list.txt --method pdr --heading-model $HEADING -q \
    --json $OUT/table3_${list}.json | tee $OUT/table3_${list}.txt
done
python benchmarks/sim_tables.py $OUT > models/notes/simulated_benchmark.md
cat models/notes/simulated_benchmark.md

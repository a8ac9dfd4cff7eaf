#!/usr/bin/env bash
# Export the OxIOD-trained checkpoints to models/, evaluate them on the validation split through
# the runtime, and write their model cards. Run from the repo root after the training runs:
#   bash benchmarks/ship_oxiod_models.sh [resnet tcn lstm]
set -euo pipefail
OX=../shared/oxiod
mkdir -p runs/ship
ronin evaluate --gt $OX --list $OX/splits/val.txt --method pdr --method ndi -q --json runs/ship/val_baselines.json > runs/ship/val_baselines.txt
archs=${*:-resnet tcn lstm}
for arch in $archs; do
  run=runs/${arch}_oxiod
  [ -f $run/best.pt ] || { echo "no $run/best.pt"; continue; }
  ronin export $run/best.pt -o models/ronin_${arch}.onnx --verify-on $OX/handheld_data1_seq2 \
    --training-data "OxIOD train split (../shared/oxiod/splits/train.txt), selected on val.txt" 2>&1 | tee runs/ship/export_${arch}.txt
  ronin evaluate --gt $OX --list $OX/splits/val.txt --model models/ronin_${arch}.onnx -q \
    --json runs/ship/val_${arch}.json > runs/ship/val_${arch}.txt
  cat runs/ship/val_${arch}.txt
  python -m export.model_card --run $run --onnx models/ronin_${arch}.onnx --eval runs/ship/val_${arch}.json \
    --baselines runs/ship/val_baselines.json --export-log runs/ship/export_${arch}.txt \
    --command "ronin train --config configs/${arch}_oxiod.toml $(cat $run/train_command_extra.txt 2>/dev/null || true)" \
    --command "ronin export $run/best.pt -o models/ronin_${arch}.onnx --verify-on $OX/handheld_data1_seq2 --training-data \"OxIOD train split (../shared/oxiod/splits/train.txt), selected on val.txt\"" \
    --command "ronin evaluate --gt $OX --list $OX/splits/val.txt --model models/ronin_${arch}.onnx --json val_${arch}.json" \
    --notes models/notes/oxiod_limitations.md --out models/ronin_${arch}.md
done

#!/usr/bin/env bash
# Export the trained checkpoints to models/, evaluate them through the runtime (`ronin evaluate`
# on the ONNX files) and write their model cards. Run from the repo root after the training runs
# (see each card's "Reproduce" section):   bash benchmarks/ship_models.sh [resnet] [tcn] [lstm] [heading]
# CARD_ONLY=1 rewrites the velocity models' cards (new notes sections) without exporting again.
set -euo pipefail
OX=../shared/oxiod
SIM=runs/simdata
OUT=runs/ship
mkdir -p $OUT
DATA=${DATA:-"OxIOD train split (../shared/oxiod/splits/train.txt), selected on val.txt"}

ship_velocity() {  # arch, run folders (first..last stage)
  local arch=$1; shift
  local last=${@: -1}
  local ckpt=${CKPT:-$last/best.pt}   # CKPT=... picks another checkpoint of the last stage (e.g. swa.pt)
  local train_cmds=()
  local init=""
  for run in "$@"; do
    train_cmds+=(--command "$(cat $run/train_command.txt)")
  done
  local stride=${STRIDE:+--stride $STRIDE}
  local span=${SPAN:+--direction-span $SPAN}   # the walking-direction span measured best (models/notes/direction_fusion.md)
  if [[ -z ${CARD_ONLY:-} ]]; then  # CARD_ONLY=1: rewrite the card from the last export's log and evaluation
    ronin export $ckpt -o models/ronin_${arch}.onnx --verify-on $OX/handheld_data1_seq2 $stride $span \
      --training-data "$DATA" 2>&1 | tee $OUT/export_${arch}.txt
    [[ -z ${FRAME:-} ]] || python -m ronin_export.heading_frame models/ronin_${arch}.onnx $FRAME   # models/notes/face_down.md
    ronin evaluate --gt $OX --list $OX/splits/val.txt --model models/ronin_${arch}.onnx --no-heading -q \
      --json $OUT/val_${arch}.json | tee $OUT/val_${arch}.txt
  fi
  local runs=()
  for run in "$@"; do runs+=(--run $run); done
  python -m ronin_export.model_card "${runs[@]}" --onnx models/ronin_${arch}.onnx --eval $OUT/val_${arch}.json \
    --baselines $OUT/val_baselines.json --export-log $OUT/export_${arch}.txt "${train_cmds[@]}" \
    ${AVERAGE_CMD:+--command "$AVERAGE_CMD"} \
    --command "ronin export $ckpt -o models/ronin_${arch}.onnx --verify-on $OX/handheld_data1_seq2 $stride $span --training-data \"$DATA\"" \
    --command "ronin evaluate --gt $OX --list $OX/splits/val.txt --model models/ronin_${arch}.onnx --no-heading --json val_${arch}.json" \
    $(for f in ${SECTIONS:-}; do printf -- '--section %s ' "$f"; done) \
    ${HARDWARE:+--hardware "$HARDWARE"} \
    --notes ${NOTES:-models/notes/oxiod_limitations.md} --out models/ronin_${arch}.md
}

[[ -n ${CARD_ONLY:-} ]] || ronin evaluate --gt $OX --list $OX/splits/val.txt --method pdr --method ndi --no-heading -q \
  --json $OUT/val_baselines.json > $OUT/val_baselines.txt
for what in ${*:-resnet tcn lstm heading}; do
  case $what in
    # device-heading frame, re-synchronised labels (issue 8); the HACF ResNet it replaced was
    # runs/resnet_oxiod runs/resnet_oxiod_ft runs/resnet_oxiod_ft2
    # stage 3 (heading dropout) was the default in sessions 7-9 (models/notes/turned_phone.md),
    # stage 4b (the wider speed replay) in sessions 10-15 (models/notes/speed_range.md), the ninth
    # placement mix (stage 2's epoch 7, by its rule) since session 16 (models/notes/placement_mix.md)
    # (stride 10 as shipped: without it the export's default stride breaks the golden vectors)
    # in device_heading_flip since session 16 (face-down windows; models/notes/face_down.md)
    resnet) STRIDE=${STRIDE:-10} SPAN=${SPAN:-10} FRAME=${FRAME:-device_heading_flip} \
            CKPT=${CKPT:-runs/resnet_oxiod_dh_sim5h/epoch_007.pt} \
            DATA="OxIOD train split (../shared/oxiod/splits/train.txt) + simulated placements (ronin simulate -o runs/sim_all5g --subjects 11 --minutes 30 --seed 17 --rate 100), judged by the ninth try's rule" \
            ship_velocity resnet runs/resnet_oxiod_dh runs/resnet_oxiod_dh_ft \
              runs/resnet_oxiod_dh_drop runs/resnet_oxiod_dh_speed15 runs/resnet_oxiod_dh_sim5g runs/resnet_oxiod_dh_sim5h ;;
    # the HACF TCN and LSTM they replaced were runs/tcn_oxiod and runs/lstm_oxiod (15 min each)
    tcn) SPAN=${SPAN:-0} FRAME=${FRAME:-device_heading_flip} ship_velocity tcn ${TCN_RUNS:-runs/tcn_oxiod_dh} ;;
    # exported through its integration layer (one mean velocity per 400-frame window), so its
    # stride is the ResNet's overlap, window / 20 (models/notes/lstm_dh.md)
    lstm) STRIDE=${STRIDE:-20} SPAN=${SPAN:-10} ship_velocity lstm ${LSTM_RUNS:-runs/lstm_oxiod_dh} ;;
    heading)
      run=runs/heading_sim_fixed   # the fixed simulator, session 16 (runs/heading_sim before)
      ronin export $run/best.pt -o models/ronin_heading.onnx \
        --training-data "SYNTHETIC: ronin simulate --subjects 30 --minutes 180 --seed 0 (train.txt)" 2>&1 | tee $OUT/export_heading.txt
      for list in test_seen test_unseen; do
        ronin evaluate --gt $SIM --list $SIM/$list.txt --method pdr --heading-model models/ronin_heading.onnx -q \
          --json $OUT/heading_${list}.json | tee $OUT/heading_${list}.txt
      done
      train_cmds=()
      while IFS= read -r line; do train_cmds+=(--command "$line"); done < $run/train_command.txt
      python -m ronin_export.model_card --run $run --onnx models/ronin_heading.onnx --eval $OUT/heading_test_seen.json \
        --baselines $OUT/heading_test_seen.json --export-log $OUT/export_heading.txt \
        --eval-title "Simulated test_seen (subjects seen in training)" \
        --extra-eval "Simulated test_unseen (subjects never seen)=$OUT/heading_test_unseen.json" \
        --command "ronin simulate -o $SIM --subjects 30 --minutes 180 --seed 0" \
        "${train_cmds[@]}" \
        --command "ronin export $run/best.pt -o models/ronin_heading.onnx --training-data \"SYNTHETIC: ronin simulate --subjects 30 --minutes 180 --seed 0 (train.txt)\"" \
        --command "ronin evaluate --gt $SIM --list $SIM/test_unseen.txt --method pdr --heading-model models/ronin_heading.onnx --json heading_test_unseen.json" \
        --notes models/notes/heading_limitations.md --out models/ronin_heading.md ;;
  esac
done

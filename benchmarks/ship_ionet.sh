#!/usr/bin/env bash
# The bf16 IONet run judged by its rule (models/notes/ionet_bf16.md, fixed before it trained):
# its best validation-loss checkpoint, exported as the shipped IONet is, replaces
# models/ronin_ionet.onnx only if its val mean ATE and RTE are both below the shipped IONet's,
# both measured here. Either way the run's record (config.toml, log.csv, train_command.txt, the
# export log and the val JSON) is copied to models/runs/NAME/ so the card can be rebuilt later
# without runs/.   bash benchmarks/ship_ionet.sh [RUN]      (default runs/ionet_bf16)
set -euo pipefail
RUN=${1:-runs/ionet_bf16}
OX=../shared/oxiod
OUT=runs/ship
REC=models/runs/$(basename "$RUN")
DATA="OxIOD train split (../shared/oxiod/splits/train.txt), selected on val.txt"
mkdir -p "$OUT" "$REC"
ronin export "$RUN/best.pt" -o "$OUT/ionet_candidate.onnx" --stride 10 --verify-on $OX/handheld_data1_seq2 \
  --training-data "$DATA" 2>&1 | tee "$REC/export.txt"
ronin evaluate --gt $OX --list $OX/splits/val.txt --model "$OUT/ionet_candidate.onnx" --no-heading -q \
  --json "$REC/val.json" | tail -1
ronin evaluate --gt $OX --list $OX/splits/val.txt --model models/ronin_ionet.onnx --no-heading -q \
  --json "$OUT/val_ionet_shipped.json" | tail -1
[[ -f $OUT/val_baselines.json ]] || ronin evaluate --gt $OX --list $OX/splits/val.txt --method pdr --method ndi \
  --no-heading -q --json $OUT/val_baselines.json > /dev/null
cp "$RUN/config.toml" "$RUN/log.csv" "$REC/"
echo "nice -n 10 env OMP_NUM_THREADS=1 ronin train --config configs/ionet_oxiod.toml --set run.out_dir=$RUN --set optim.precision=bf16 --set optim.epochs=14 --set optim.max_minutes=125 --set optim.threads=1" \
  > "$REC/train_command.txt"
verdict=$(python - "$REC/val.json" "$OUT/val_ionet_shipped.json" <<'PY'
import json, sys
new, old = (json.load(open(p))["mean"] for p in sys.argv[1:3])
pick = lambda m: next(v for k, v in m.items() if "ionet" in k) if "ate_m" not in m else m
new, old = pick(new), pick(old)
ok = new["ate_m"] < old["ate_m"] and new["rte_m"] < old["rte_m"]
print(f"candidate {new['ate_m']:.2f} / {new['rte_m']:.2f} m, shipped {old['ate_m']:.2f} / {old['rte_m']:.2f} m: "
      + ("replaces it" if ok else "not shipped"))
PY
)
echo "$verdict"
if [[ $verdict == *"replaces it"* ]]; then
  cp "$OUT/ionet_candidate.onnx" models/ronin_ionet.onnx
  python -m ronin_export.model_card --run "$REC" --onnx models/ronin_ionet.onnx --eval "$REC/val.json" \
    --baselines $OUT/val_baselines.json --export-log "$REC/export.txt" \
    --command "$(cat "$REC/train_command.txt")" \
    --command "ronin export $RUN/best.pt -o models/ronin_ionet.onnx --stride 10 --verify-on $OX/handheld_data1_seq2 --training-data \"$DATA\"" \
    --command "ronin evaluate --gt $OX --list $OX/splits/val.txt --model models/ronin_ionet.onnx --no-heading --json val_ionet.json" \
    --section models/notes/ionet.md --section models/notes/ionet_bf16.md \
    --hardware "${HARDWARE:-2 CPU cores (Intel Xeon, AVX-512 with VNNI, BF16 and AMX), 1 training thread beside other work, no GPU}" \
    --notes models/notes/oxiod_limitations.md --out models/ronin_ionet.md
fi

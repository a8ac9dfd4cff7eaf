#!/usr/bin/env bash
# The body-heading network retrained on the fixed simulator, judged by its rule
# (models/notes/heading_real_walks.md, "Retraining on the fixed simulator"): the candidate (best
# validation loss) and the shipped network on the fixed simdata's test_seen / test_unseen walks,
# then the candidate against the walking direction on OxIOD's val walks.
#   bash benchmarks/judge_heading_s16.sh [RUN] [OUT]   (default runs/heading_sim_fixed runs/rule_s16_heading)
set -euo pipefail
RUN=${1:-runs/heading_sim_fixed}
OUT=${2:-runs/rule_s16_heading}
DATA="SYNTHETIC: ronin simulate --subjects 30 --minutes 180 --seed 0 (train.txt), fixed gait (session 16)"
mkdir -p $OUT
ronin export $RUN/best.pt -o $OUT/heading.onnx --training-data "$DATA" 2>&1 | tee $OUT/export.txt
for list in test_seen test_unseen; do
  for who in shipped candidate; do
    model=models/ronin_heading.onnx; [[ $who == candidate ]] && model=$OUT/heading.onnx
    [[ -f $OUT/${who}_$list.json && $who == shipped ]] || \
      ronin evaluate --gt runs/simdata --list runs/simdata/$list.txt --method pdr --heading-model $model -q \
        --json $OUT/${who}_$list.json > $OUT/${who}_$list.txt 2>&1
  done
done
python - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
for who in ("shipped", "candidate"):
    maes = []
    for name in ("test_seen", "test_unseen"):
        rows = json.load(open(f"{out}/{who}_{name}.json"))["sequences"]
        maes += [r["heading_mae_deg"] for r in rows if r.get("heading_mae_deg") is not None]
    print(f"{who}: heading MAE mean over {len(maes)} walks {sum(maes) / len(maes):.1f} deg")
PY
python benchmarks/heading_vs_walking.py --heading-model $OUT/heading.onnx | tee $OUT/vs_walking.txt

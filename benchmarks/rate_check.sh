#!/usr/bin/env bash
# Does the default model hold when a phone logs slower than OxIOD's 100 Hz (many Android apps log
# at 50 Hz or less)? Keeps every k-th row of the IMU and ground-truth files of the validation
# walks that carry real timestamps (the large_scale ones: the Vicon-room files have truncated
# times, which the reader replaces by the row index at 100 Hz) and evaluates the default and PDR.
#   bash benchmarks/rate_check.sh [OUT_DIR]      (default runs/rate_check)
set -euo pipefail
if [[ ${1:-} == -h || ${1:-} == --help ]]; then sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
OX=${OXIOD_DIR:?set OXIOD_DIR to your copy of OxIOD}
OUT=${1:-runs/rate_check}
SEQS="large_scale_floor4_seq10 large_scale_floor4_seq11 large_scale_floor4_seq12"
mkdir -p "$OUT"
printf '%s\n' $SEQS > "$OUT/list.txt"
for k in 1 2 4; do
  for s in $SEQS; do
    mkdir -p "$OUT/every$k/$s"
    for f in $OX/$s/*.csv; do awk -v k=$k 'NR % k == 1 || k == 1' "$f" > "$OUT/every$k/$s/$(basename "$f")"; done
  done
  echo "== $((100 / k)) Hz"
  ronin evaluate --gt "$OUT/every$k" --list "$OUT/list.txt" --method model --method pdr --no-heading -q \
    --json "$OUT/every$k.json" 2>/dev/null | grep -E "^large|^mean"
done

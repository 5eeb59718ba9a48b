#!/usr/bin/env bash
# Train the generalist arms on generated maps, test them unchanged on 200 held-out generated
# maps and the named maps, and write this folder's tables and figure. Every step resumes:
# re-running goes on with unfinished runs and untested (policy, map) pairs.
# RUNS is where the runs go (default runs/generalist); SEEDS the training seeds (default 0).
set -euo pipefail
cd "$(dirname "$0")/../.."
RUNS=${RUNS:-runs/generalist}
SEEDS=${SEEDS:-0}
STEPS=${STEPS:-150000}
HERE=results/generalist
mkdir -p "$RUNS"

# the held-out maps: 40 of each family, seed 2000 (training draws from seed 1000)
[ -d "$RUNS"/heldout ] || dlmkit maps all -n 40 --seed 2000 -o "$RUNS"/heldout -q

# one arm: NAME OBSERVATION CURRICULUM; the same budget, ε schedule and updates for each
train() {
    local out="$RUNS/$1-s$4"
    if [ -f "$out/policy.pt" ] || [ -f "$out/checkpoint.pt" ]; then
        dlmkit train --resume "$out" --env-steps "$STEPS" --no-progress
    else
        dlmkit train --maps all:200@1000 --observation "$2" --curriculum "$3" --seed "$4" \
            --step-limit path --env-steps "$STEPS" --batch-size 256 --train-every 2 \
            --epsilon-source run --epsilon-episodes 600 --threads 1 --no-progress --out "$out"
    fi
}
runs=()
for s in $SEEDS; do
    train dr-sense sensing NC "$s"
    train mlrn-sense sensing MLRN "$s"
    runs+=("dr-sense-s$s=$RUNS/dr-sense-s$s" "mlrn-sense-s$s=$RUNS/mlrn-sense-s$s")
done

python "$HERE"/transfer.py "$RUNS"/transfer --heldout "$RUNS"/heldout --runs "${runs[@]}"
cp "$RUNS"/transfer/rows.csv "$HERE"/rows.csv
cp "$RUNS"/transfer/summary.json "$HERE"/transfer.json
cp "$RUNS"/transfer/table.md "$HERE"/table.md
python "$HERE"/figure.py "$HERE"/transfer.json -o "$HERE"/transfer.png
# the shipped policy: the DR arm with the sensing observation, seed 0
cp "$RUNS"/dr-sense-s0/{policy.pt,config.json,log.csv,summary.json} "$HERE"/
dlmkit render examples/maps/nav2/depot.yaml --goal 5 7.5 --policy "$HERE"/policy.pt --seed 2 \
    --dlm --every 2 --size 640 -o "$HERE"/depot.gif
echo "wrote $HERE: rows.csv, transfer.json, table.md, transfer.png, the policy, depot.gif"

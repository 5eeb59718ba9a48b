#!/usr/bin/env bash
# Train the generalist arms on 1000 generated maps, test them unchanged on 200 held-out
# generated maps and the named maps, and write this folder. Every step resumes: re-running
# goes on with unfinished runs and untested (policy, map) pairs.
# RUNS is where the runs go (default runs/generalist); SEEDS the training seeds (default 0).
set -euo pipefail
cd "$(dirname "$0")/../.."
RUNS=${RUNS:-runs/generalist}
SEEDS=${SEEDS:-0}
HERE=results/generalist
mkdir -p "$RUNS"

# the held-out maps: 40 of each family, seed 2000 (training draws from all:200@1000)
[ -d "$RUNS"/heldout ] || dlmkit maps all -n 40 --seed 2000 -o "$RUNS"/heldout -q

# one arm to STEPS env steps: NAME OBSERVATION CURRICULUM SEED STEPS; the same ε schedule,
# updates and step limit for each; a finished run resumed with a larger budget goes on
train() {
    local out="$RUNS/$1-s$4"
    if [ -f "$out/checkpoint.pt" ]; then
        dlmkit train --resume "$out" --env-steps "$5" --no-progress
    else
        dlmkit train --maps all:200@1000 --observation "$2" --curriculum "$3" --seed "$4" \
            --step-limit path --env-steps "$5" --batch-size 256 --train-every 2 \
            --epsilon-source run --epsilon-episodes 600 --threads 1 --no-progress --out "$out"
    fi
}
arms=("mlrn-geo geodesic MLRN" "dr-geo geodesic NC" "dr-sense sensing NC" "mlrn-sense sensing MLRN")
late=() early=()
for s in $SEEDS; do
    for arm in "${arms[@]}"; do
        set -- $arm
        train "$1" "$2" "$3" "$s" 50000  # the ablation's budget: the policy kept at 50k steps
        mkdir -p "$RUNS/at50k/$1-s$s"
        [ -f "$RUNS/at50k/$1-s$s/policy.pt" ] ||
            cp "$RUNS/$1-s$s"/{policy.pt,config.json,summary.json} "$RUNS/at50k/$1-s$s/"
        train "$1" "$2" "$3" "$s" 120000
        late+=("$1-s$s=$RUNS/$1-s$s") early+=("${1}50k-s$s=$RUNS/at50k/$1-s$s")
    done
done

T=$HERE/transfer.py
python $T "$RUNS"/t120 --heldout "$RUNS"/heldout --runs "${late[@]}"  # with both references
python $T "$RUNS"/t50k --heldout "$RUNS"/heldout --references --runs "${early[@]}"
python $T "$RUNS"/transfer --merge "$RUNS"/t120 "$RUNS"/t50k
cp "$RUNS"/transfer/rows.csv "$HERE"/rows.csv
cp "$RUNS"/transfer/summary.json "$HERE"/transfer.json
cp "$RUNS"/transfer/table.md "$HERE"/table.md
python "$HERE"/figure.py "$HERE"/transfer.json -o "$HERE"/transfer.png
# the shipped policy: MLRN with the geodesic observation, seed 0 (the one arm on every target)
cp "$RUNS"/mlrn-geo-s0/{policy.pt,config.json,log.csv,summary.json} "$HERE"/
dlmkit render examples/maps/nav2/depot.yaml --goal 5 7.5 --policy "$HERE"/policy.pt --seed 9 \
    --dlm --every 2 --size 640 -o "$HERE"/depot.gif
echo "wrote $HERE: rows.csv, transfer.json, table.md, transfer.png, the policy, depot.gif"

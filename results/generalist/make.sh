#!/usr/bin/env bash
# Train the generalist arms on 1000 generated maps, test them unchanged on 200 held-out
# generated maps and the named maps, and write this folder. Every step resumes: re-running
# goes on with unfinished runs and untested (policy, map) pairs.
# RUNS is where the runs go (default runs/generalist); SEEDS the training seeds (default 0 1 2);
# MORE_SEEDS (default 3 4) the further seeds of uniform maps, FLRN and the skewed set's arms
# (Syllabus's apart). The ablation's 50k policies are kept for seed 0, and the 60k policies of
# uniform maps and FLRN for every seed (the budget comparison).
set -euo pipefail
cd "$(dirname "$0")/../.."
RUNS=${RUNS:-runs/generalist}
SEEDS=${SEEDS:-0 1 2}
MORE_SEEDS=${MORE_SEEDS-3 4}
HERE=results/generalist
mkdir -p "$RUNS"

# the held-out maps: 40 of each family, seed 2000 (training draws from all:200@1000)
[ -d "$RUNS"/heldout ] || dlmkit maps all -n 40 --seed 2000 -o "$RUNS"/heldout -q
dlmkit cache --build all:200@1000  # every training map's DLM, on every CPU

# one run into OUT: OUT SEED STEPS [flags]; the same learner, ε schedule, updates and step limit
# for each; a finished run resumed with a larger budget goes on
run() {
    local out=$1 seed=$2 steps=$3
    shift 3
    if [ -f "$out/checkpoint.pt" ]; then
        dlmkit train --resume "$out" --env-steps "$steps" --no-progress
    else
        dlmkit train --seed "$seed" --step-limit path --env-steps "$steps" --batch-size 256 \
            --train-every 2 --epsilon-source run --epsilon-episodes 600 --threads 1 --no-progress \
            --out "$out" "$@"
    fi
}
# one arm over the training maps: NAME OBSERVATION CURRICULUM SEED STEPS [flags]
train() {
    local name=$1 obs=$2 cur=$3 seed=$4 steps=$5
    shift 5
    run "$RUNS/$name-s$seed" "$seed" "$steps" --maps all:200@1000 --observation "$obs" \
        --curriculum "$cur" "$@"
}
# an arm trained to STEPS, its policy then kept in at50k/, at60k/ …, its label added to the
# array named INTO: NAME OBSERVATION CURRICULUM SEED STEPS INTO
snapshot() {
    local -n into=$6
    local run=$RUNS/$1-s$4 at=$RUNS/at${5%000}k/$1-s$4
    train "$1" "$2" "$3" "$4" "$5"
    if [ ! -f "$at/policy.pt" ]; then
        if [ "$(python -c 'import json, sys; print(json.load(open(sys.argv[1]))["env_steps"])' \
            "$run/summary.json")" -gt "$5" ]; then
            echo "make.sh: $run went past $5 steps before its policy there was kept" >&2
            exit 2
        fi
        mkdir -p "$at"
        cp "$run"/{policy.pt,config.json,summary.json} "$at/"
    fi
    into+=("$1${5%000}k-s$4=$at")
}
# whether seed $1 is one of SEEDS (the further seeds train uniform maps and FLRN alone)
core_seed() { [[ " $SEEDS " == *" $1 "* ]]; }
arms=("mlrn-geo geodesic MLRN" "dr-geo geodesic NC" "dr-sense sensing NC" "mlrn-sense sensing MLRN")
late=() early=() mid=() specialists=()
for s in $SEEDS $MORE_SEEDS; do
    for arm in "${arms[@]}"; do
        set -- $arm
        [ "$1" = dr-geo ] || core_seed "$s" || continue
        if [ "$s" = 0 ]; then  # the ablation's budget: the policy kept at 50k steps
            snapshot "$1" "$2" "$3" "$s" 50000 early
        fi
        if [ "$1" = dr-geo ]; then  # the budget comparison: the policy kept at 60k steps
            snapshot "$1" "$2" "$3" "$s" 60000 mid
        fi
        if [ "$1-s$s" = mlrn-geo-s2 ]; then  # the timed run on both cores
            train "$1" "$2" "$3" "$s" 120000 --threads 2
        else
            train "$1" "$2" "$3" "$s" 120000
        fi
        late+=("$1-s$s=$RUNS/$1-s$s")
    done
    # learnability over (family, band): 25 tasks, a map of the family uniformly
    snapshot flrn-geo geodesic FLRN "$s" 60000 mid
    train flrn-geo geodesic FLRN "$s" 120000
    late+=("flrn-geo-s$s=$RUNS/flrn-geo-s$s")
    core_seed "$s" || continue
    # Syllabus's Learnability over the same (map, band) tasks, the same settings otherwise
    python $HERE/syllabus_arm.py "$RUNS/syl-geo-s$s" --seed "$s"
    late+=("syl-geo-s$s=$RUNS/syl-geo-s$s")
    # the depot's specialist: the same learner and budget on the depot alone
    out="$RUNS/depot-nc-s$s"
    run "$out" "$s" 120000 --map examples/maps/nav2/depot.yaml --goal 5 7.5 \
        --observation geodesic --curriculum NC
    specialists+=("depot-nc-s$s=$out")
done
# the same learner where the reward is sparse (+1 on success, no shaping): FLRN against uniform
for s in $SEEDS; do
    for arm in "flrn-sparse FLRN" "dr-sparse NC"; do
        set -- $arm
        train "$1" geodesic "$2" "$s" 120000 --reward sparse
        late+=("$1-s$s=$RUNS/$1-s$s")
    done
done
# a skewed set of training maps: 200 of each easy family, 20 of halls and 20 of clutter (the
# hard ones); uniform maps, families balanced (FDR) and FLRN over it, then Syllabus's
# Learnability over its (map, band) tasks with the same settings (those of dr-skew-s0's run)
SKEW=(rooms,shelves,corridors:200@1000 halls,clutter:20@1000)
for s in $SEEDS $MORE_SEEDS; do
    for arm in "dr-skew NC" "fdr-skew FDR" "flrn-skew FLRN"; do
        set -- $arm
        run "$RUNS/$1-s$s" "$s" 120000 --maps "${SKEW[@]}" --observation geodesic --curriculum "$2"
        late+=("$1-s$s=$RUNS/$1-s$s")
    done
    core_seed "$s" || continue
    python $HERE/syllabus_arm.py "$RUNS/syl-skew-s$s" --seed "$s" --like "$RUNS/dr-skew-s0/config.json"
    late+=("syl-skew-s$s=$RUNS/syl-skew-s$s")
done
# REV, the reverse curriculum, over the bins pooled across maps, maps uniform: sparse, seed 0
train rev-sparse geodesic REV 0 120000 --reward sparse
late+=("rev-sparse-s0=$RUNS/rev-sparse-s0")
# GS over the many maps (bins of the total DLM pooled over maps, maps uniform), seed 0
train gs-geo geodesic GS 0 120000
late+=("gs-geo-s0=$RUNS/gs-geo-s0")

T=$HERE/transfer.py
python $T "$RUNS"/t120 --heldout "$RUNS"/heldout --runs "${late[@]}"  # with both references
python $T "$RUNS"/t50k --heldout "$RUNS"/heldout --references --runs "${early[@]}"
python $T "$RUNS"/t60k --heldout "$RUNS"/heldout --references --runs "${mid[@]}"
python $T "$RUNS"/tdepot --named depot --references --runs "${specialists[@]}"
python $T "$RUNS"/transfer --merge "$RUNS"/t120 "$RUNS"/t50k "$RUNS"/t60k "$RUNS"/tdepot \
    --paired mlrn-geo:dr-geo flrn-geo:dr-geo mlrn-geo:syl-geo flrn-geo:syl-geo syl-geo:dr-geo \
    mlrn-sense:dr-sense flrn-geo60k:dr-geo60k flrn-sparse:dr-sparse \
    rev-sparse:dr-sparse flrn-skew:dr-skew fdr-skew:dr-skew flrn-skew:fdr-skew \
    flrn-skew:syl-skew syl-skew:dr-skew
cp "$RUNS"/transfer/rows.csv "$HERE"/rows.csv
cp "$RUNS"/transfer/summary.json "$HERE"/transfer.json
cp "$RUNS"/transfer/table.md "$HERE"/table.md
# each curriculum against its control, by how hard the map is
for pair in "flrn-geo dr-geo" "mlrn-geo dr-geo" "syl-geo dr-geo" "flrn-skew dr-skew" \
    "flrn-skew fdr-skew"; do
    # shellcheck disable=SC2086
    python "$HERE"/by_difficulty.py "$HERE"/rows.csv $pair && echo
done > "$HERE"/by_difficulty.md
figure=(dr-sense mlrn-sense dr-geo scripted field dr-geo50k dr-sense50k mlrn-sense50k mlrn-geo
    syl-geo gs-geo flrn-geo)  # the dense reward; the 60k and sparse arms are in table.md
python "$HERE"/figure.py "$HERE"/transfer.json -o "$HERE"/transfer.png --arms "${figure[@]}"
# the shipped policy: MLRN with the geodesic observation, seed 0
cp "$RUNS"/mlrn-geo-s0/{policy.pt,config.json,log.csv,summary.json} "$HERE"/
dlmkit render examples/maps/nav2/depot.yaml --goal 5 7.5 --policy "$HERE"/policy.pt --seed 9 \
    --dlm --every 2 --size 640 -o "$HERE"/depot.gif
echo "wrote $HERE: rows.csv, transfer.json, table.md, by_difficulty.md, transfer.png, the policy, depot.gif"

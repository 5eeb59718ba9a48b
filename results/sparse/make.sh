#!/usr/bin/env bash
# Sparse reward on the warehouse (`--reward sparse`: +1 on success and the contact penalty, no
# shaping) at one budget for every arm: 100 000 env steps, 2.6 times the 38 638 of a dense
# 1000-episode NC run (results/table4, the mean of NC's three seeds). NC beside the curricula
# that follow the learner; the tuned setting with the geodesic observation; the 200-start test.
# Then the hall: REV against NC at the same budget (2.6 times the 38 133 steps of
# results/hall/nc-s0), into hall/.
# SEEDS (default 0 1 2 3 4) and PRESETS (default NC GS LRN REV PP1A) choose the runs; RUNS and
# HALL_RUNS are the sweeps' folders (default runs/sparse/wh-100k, runs/sparse/hall-100k);
# re-running goes on where it stopped. runs/ and hall/runs/ here hold the record of each finished
# run (config, log, test): the sweeps start from them and train the rest.
set -euo pipefail
cd "$(dirname "$0")/../.."
RUNS=${RUNS:-runs/sparse/wh-100k}
HALL_RUNS=${HALL_RUNS:-runs/sparse/hall-100k}
SEEDS=${SEEDS:-0 1 2 3 4}
PRESETS=${PRESETS:-NC GS LRN REV PP1A}
HERE=results/sparse

python results/records.py "$HERE"/runs "$RUNS" > /dev/null
# shellcheck disable=SC2086
dlmkit table4 --no-progress --setting tuned --reward sparse --observation geodesic \
    --env-steps 100000 --out "$RUNS" --seeds $SEEDS --presets $PRESETS > /dev/null
python results/records.py "$RUNS" "$HERE"/runs
cp "$RUNS"/{table.md,table.csv,table.json,table.png,curves.png,sittings.jsonl} "$HERE"/
# shellcheck disable=SC2086
python results/paired.py "$RUNS" $PRESETS > "$HERE"/paired.txt  # each one minus the first (NC)

python results/records.py "$HERE"/hall/runs "$HALL_RUNS" > /dev/null
# shellcheck disable=SC2086
dlmkit table4 --no-progress --setting tuned --reward sparse --observation geodesic \
    --map examples/maps/hall.yaml --env-steps 100000 --out "$HALL_RUNS" --seeds $SEEDS \
    --presets NC REV > /dev/null
python results/records.py "$HALL_RUNS" "$HERE"/hall/runs
cp "$HALL_RUNS"/{table.md,table.csv,table.json,table.png,curves.png,sittings.jsonl} "$HERE"/hall/
python results/paired.py "$HALL_RUNS" NC REV > "$HERE"/hall/paired.txt
echo "wrote $HERE: table.*, curves.png, sittings.jsonl, paired.txt, and the same in hall/"

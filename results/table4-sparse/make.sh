#!/usr/bin/env bash
# The paper's Table 4 where its premise holds: every row with `--reward sparse` (no shaping),
# the tuned setting with the geodesic observation, the paper's 1000 episodes (PP2 2000), 3
# seeds, the warehouse, the 200-start test; dlmkit's curricula that follow the learner (GS,
# LRN, REV, PP1A) as extra rows. Made like results/table4 and compared with the paper and
# with the dense table there.
# Beside them NC at PP2's 2000 episodes (3 seeds, into nc2000/), the control at equal episodes.
# RUNS is the sweep's folder (default runs/table4-sparse; NC's at 2000 episodes: RUNS-nc2000);
# re-running resumes; COLLECT=1 only tabulates; the tables here are replaced only by one with
# every row and seed they hold, trained and tested the same way (FORCE=1 replaces them anyway).
# runs/ and nc2000/runs/ here hold the record of every finished run (config, log, test): the
# sweeps start from them and train the rest.
set -euo pipefail
cd "$(dirname "$0")/../.."
RUNS=${RUNS:-runs/table4-sparse}
NC2000=$RUNS-nc2000
HERE=results/table4-sparse
T4=results/table4

# sweep FOLDER SHIPPED ARGS...: dlmkit table4 ARGS into FOLDER, started from the run records in
# SHIPPED/runs and shipping there what it finishes; SHIPPED/table.json is kept unless the new
# table holds every row and seed it does (or FORCE=1)
sweep() {
    local runs=$1 shipped=$2
    shift 2
    python results/records.py "$shipped"/runs "$runs" > /dev/null
    OMP_NUM_THREADS=1 dlmkit table4 "$@" --setting tuned --reward sparse --observation geodesic \
        --no-progress --out "$runs" ${COLLECT:+--collect} > /dev/null
    python results/records.py "$runs" "$shipped"/runs
    if [ -z "${FORCE:-}" ] && [ -e "$shipped"/table.json ]; then
        python $T4/may_replace.py "$shipped"/table.json "$runs"/table.json
    fi
}

sweep "$RUNS" "$HERE" --presets ALL GS LRN REV PP1A --seeds 0 1 2
cp "$RUNS"/{table.md,table.csv,table.json,table.png,curves.png,sittings.jsonl} "$HERE"/
python $T4/export_starts.py "$RUNS" --out "$HERE"
python $T4/training.py "$RUNS" > "$HERE"/training.md

sweep "$NC2000" "$HERE"/nc2000 --presets NC --episodes 2000 --seeds 0 1 2
cp "$NC2000"/{table.md,table.json,sittings.jsonl} "$HERE"/nc2000/
python $T4/compare.py "$HERE"/table.json --starts "$HERE" --extra NC2000="$HERE"/nc2000/table.json \
    > "$HERE"/compare.txt
python $T4/compare.py $T4/table.json > "$HERE"/compare-dense.txt  # the dense table, same tests
echo "wrote $HERE: table.*, curves.png, sittings.jsonl, starts.csv, outcomes.csv, training.md, compare*.txt, nc2000/"

#!/usr/bin/env bash
# Reproduce every number and figure from nothing: regenerate the demonstrations, retrain
# every shipped policy with its default train command, and rerun the report on them.
#
#     ./reproduce.sh [FOLDER]     # default FOLDER: reproduced
#
# Everything goes under FOLDER: FOLDER/data (FOLDER/data/expert: the path tracker's
# intersection drives), FOLDER/policies (FOLDER/policies/expert: the intersection policies
# trained on those, the report's comparison rows), FOLDER/reports, and FOLDER/times.txt with
# the seconds each step took. The shipped data/, policies/ and reports/ are left alone;
# `./reproduce.sh .` regenerates those in place instead.
# The report's tables say whether each retrained policy meets its target.
set -euo pipefail
cd "$(dirname "$0")"

out="${1:-reproduced}"
data="$out/data"
policies="$out/policies"
times="$out/times.txt"
mkdir -p "$out"
: > "$times"

step() {  # run a command, log how long it took
    local start=$SECONDS
    echo "==> $*"
    "$@"
    echo "$((SECONDS - start)) s  $*" | tee -a "$times"
}

started=$SECONDS

# 1. The demonstrations (seeded: the same bytes as the shipped data/): the default drivers
#    (in the intersection the keyboard human), the path tracker's intersection drives, and
#    the intersection drives of several people (data/people: what its Gaussian policies
#    learn from).
step python collect_data.py --out "$data"
step python collect_data.py --scenario intersection --driver expert --out "$data/expert"
step python collect_data.py --scenario intersection --driver people --seed 100000 --out "$data/people"
if [ "$data" != "data" ] && [ "$data" != "./data" ]; then
    for file in "$data"/*.npy "$data"/expert/*.npy "$data"/people/*.npy; do
        shipped="data/${file#"$data"/}"
        if cmp -s "$file" "$shipped"; then same="identical to"; else same="DIFFERS from"; fi
        echo "$file is $same $shipped" | tee -a "$times"
    done
fi

# 2. Every shipped policy, with the train scripts' default --epochs, --lr and --seed.
for goal in left straight right all; do
    step python train_il.py --scenario intersection --goal "$goal" --data-dir "$data" --policy-dir "$policies"
done
for goal in left straight right; do  # the intersection's from the people's drives
    step python train_ildist.py --scenario intersection --goal "$goal" \
        --data-dir "$data/people" --policy-dir "$policies"
done
for scenario_goal in lanechange:left lanechange:right circularroad:inner circularroad:outer; do
    step python train_ildist.py --scenario "${scenario_goal%%:*}" --goal "${scenario_goal##*:}" \
        --data-dir "$data" --policy-dir "$policies"
done
step python train_coil.py --scenario intersection --data-dir "$data" --policy-dir "$policies"

# 2b. For comparison: the intersection's policies, the same default commands, trained on
#     the path tracker's drives (the report's rows "path tracker").
for goal in left straight right all; do
    step python train_il.py --scenario intersection --goal "$goal" \
        --data-dir "$data/expert" --policy-dir "$policies/expert"
done
for goal in left straight right; do
    step python train_ildist.py --scenario intersection --goal "$goal" \
        --data-dir "$data/expert" --policy-dir "$policies/expert"
done
step python train_coil.py --scenario intersection --data-dir "$data/expert" --policy-dir "$policies/expert"

# 3. The robot's models of the simulated keyboard human, where the checkout ships them
#    (policies/human): record the keyboard human alone, then fit
#    ILDIST networks to it.
if [ -d policies/human ]; then
    for scenario in lanechange circularroad; do
        if ls policies/human/"$scenario"_*_ILDIST.keras > /dev/null 2>&1; then
            step python shared_autonomy.py --scenario "$scenario" --driver human --record "$out/human_data" --episodes 400
            for goal in $(python -c "from utils import goals; print(' '.join(goals['$scenario']))"); do
                step python train_ildist.py --scenario "$scenario" --goal "$goal" \
                    --data-dir "$out/human_data" --policy-dir "$policies/human" --no-drive-check
            done
        fi
    done
fi

# 4. DAgger's policy (beyond the handout), from the first 25 of the new straight drives.
step python train_dagger.py --scenario intersection --goal straight --data-dir "$data" --policy-dir "$policies"

# 5. The report, on what was just made (it finds the comparison in $data/expert and
#    $policies/expert).
step python report.py --data-dir "$data" --policy-dir "$policies" --out "$out/reports"

echo "$((SECONDS - started)) s in all" | tee -a "$times"
echo "Report: $out/reports/results.md"

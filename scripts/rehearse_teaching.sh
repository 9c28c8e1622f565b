#!/usr/bin/env bash
# Issue 25's comparison: a policy trained on recorder data (teleop, kinesthetic) against the
# same recipe trained on `collect` data, scored over DDS by the installed nodes.
#   TASK=pick_lift bash scripts/rehearse_teaching.sh     (~2.5 h on 2 CPU cores as written:
#   recordings 14 min each, trainings ~23 min each, DDS scorings ~8 min each; 1.5 h with the
#   steps side by side, docs/benchmark.md)
# Records 100 demonstrations of seeds 0-99 three ways, trains SFP state imitation on camera +
# joints only (no task features, no simulator-only target) on each, and scores each on 50
# unseen seeds over DDS at each control rate. Finished steps are skipped on a re-run.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
TASK=${TASK:-pick_lift}
DEMOS=${DEMOS:-100}
EPISODES=${EPISODES:-50}
RATES=${RATES:-100 10}
STEPS=${STEPS:-$([ "$TASK" = reach ] && echo 2000 || echo 4000)}  # the rehearsals' recipes
DATA=${DATA:-data/teach/$TASK}
OUT=${OUT:-out/teach/$TASK}
# the bridge's JTC goes on from its reference (interpolate_from_desired_state, config/sim.yaml);
# FROM_DESIRED=false scores under the JTC's own default, where a grasped cube slides out of
# the fingers at 100 Hz (docs/benchmark.md)
FROM_DESIRED=${FROM_DESIRED:-true}
JTC=(--interpolate-from-desired-state)
[ "$FROM_DESIRED" = true ] || JTC=(--no-interpolate-from-desired-state)
exe() { "$ROOT/install/sfp_ros/lib/sfp_ros/$1" "${@:2}"; }
export OMP_NUM_THREADS=1
mkdir -p "$OUT"

for mode in teleop kinesthetic; do
  [ -d "$DATA/$mode" ] || exe rehearse --task "$TASK" --episodes "$DEMOS" --mode "$mode" \
    --out "$DATA/$mode" --seed 0 --logs "$OUT/logs_rehearse_$mode"
done
[ -d "$DATA/collect/$TASK" ] || exe collect --task "$TASK" --episodes "$DEMOS" --width 128 \
  --height 96 --out "$DATA/collect"

for set in teleop:$DATA/teleop kinesthetic:$DATA/kinesthetic collect:$DATA/collect/$TASK; do
  name=${set%%:*}
  [ -f "$OUT/$name/policy.safetensors" ] || exe train --data "${set#*:}" --variant sfp_state \
    --image true --depth true --features false --image-size 96x96 --image-shift 4 \
    --aux-weight 1.0 --aux-target keypoint --batch-size 64 --steps "$STEPS" --out "$OUT/$name"
done

for rate in $RATES; do
  for name in teleop kinesthetic collect; do
    [ -f "$OUT/dds_${name}_${rate}hz.json" ] || exe evaluate --task "$TASK" \
      --checkpoint "$OUT/$name/policy.safetensors" --transport dds --control-rate "$rate" \
      --episodes "$EPISODES" --seed 10000 --out "$OUT/dds_${name}_${rate}hz.json" "${JTC[@]}" \
      --label "sfp_state, $name data" --logs "$OUT/logs_eval_${name}_${rate}hz"
  done
done
exe report "$OUT"/dds_*hz.json --out "$OUT/results" --header "## $TASK: recorder data against collect data"

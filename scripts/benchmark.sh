#!/usr/bin/env bash
# Reproduces docs/results.md: record demonstrations, train every method variant on every task,
# evaluate each closed loop in the simulator, and write the table + plot.
#   bash scripts/benchmark.sh            (about 1.5 h on 2 CPU cores)
# Finished steps are skipped on a re-run (delete out/bench to start over).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
OUT=${OUT:-out/bench}
EPISODES=${EPISODES:-50}
STEPS=${STEPS:-3000}
IMAGE_STEPS=${IMAGE_STEPS:-1500}
TRAIN_VARIANTS="sfp_state sfp_action sfp_k0 sfp_latent dp_ddpm flow_chunk regression"
EVAL_VARIANTS="sfp_state sfp_action sfp_k0 sfp_latent dp_ddpm dp_ddim flow_chunk regression"
IMAGE_TRAIN="sfp_state sfp_action dp_ddpm regression"
IMAGE_EVAL="sfp_state sfp_action dp_ddpm dp_ddim regression"
exe() { "$ROOT/install/sfp_ros/lib/sfp_ros/$1" "${@:2}"; }

for task in reach pick_lift bimodal; do
  [ -d "data/state/$task" ] || exe collect --task "$task" --episodes 100 --width 0 --out data/state
  for v in $TRAIN_VARIANTS; do
    [ -f "$OUT/${task}_state/$v/policy.safetensors" ] || exe train --data "data/state/$task" \
      --variant "$v" --steps "$STEPS" --out "$OUT/${task}_state/$v"
  done
  [ -f "$OUT/${task}_state/eval.json" ] || exe evaluate --task "$task" \
    --runs "$OUT/${task}_state" --variants $EVAL_VARIANTS --episodes "$EPISODES"
done

[ -d data/image/reach ] || exe collect --task reach --episodes 100 --out data/image
for v in $IMAGE_TRAIN; do
  [ -f "$OUT/reach_image/$v/policy.safetensors" ] || exe train --data data/image/reach \
    --variant "$v" --image true --features false --batch-size 64 --steps "$IMAGE_STEPS" \
    --out "$OUT/reach_image/$v"
done
[ -f "$OUT/reach_image/eval.json" ] || exe evaluate --task reach --runs "$OUT/reach_image" \
  --variants $IMAGE_EVAL --episodes "$EPISODES"

exe report "$OUT"/{reach,pick_lift,bimodal}_state/eval.json "$OUT/reach_image/eval.json" \
  --out docs/results --header "## Results (bash scripts/benchmark.sh, $EPISODES episodes per cell)"

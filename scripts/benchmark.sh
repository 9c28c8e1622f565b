#!/usr/bin/env bash
# Reproduces docs/results.md: record demonstrations, train every method variant on every task,
# evaluate each closed loop in the simulator, and write the table + plot.
#   bash scripts/benchmark.sh            (about 4.5 h on 2 CPU cores, 3 h of it camera policies)
# Finished steps are skipped on a re-run (delete out/bench to start over).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$ROOT"
OUT=${OUT:-out/bench}
EPISODES=${EPISODES:-50}
STEPS=${STEPS:-3000}
IMAGE_STEPS=${IMAGE_STEPS:-5000}
IMAGE_DEMOS=${IMAGE_DEMOS:-200}              # per task; reach gets twice as many (see below)
IMAGE_TASKS=${IMAGE_TASKS:-reach pick_lift bimodal}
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

# camera policies: colour + aligned depth rendered at the D435's 4:3 (128x96), fitted to the
# network's 96x96 as policy_node fits the live stream; joint states, no task features
for task in $IMAGE_TASKS; do
  demos=$IMAGE_DEMOS
  # reach: one goal per demonstration, so goals are what the encoder must generalise over
  [ "$task" = reach ] && demos=$((2 * IMAGE_DEMOS))
  [ -d "data/camera/$task" ] || exe collect --task "$task" --episodes "$demos" \
    --width 128 --height 96 --out data/camera
  for v in $IMAGE_TRAIN; do
    [ -f "$OUT/${task}_camera/$v/policy.safetensors" ] || exe train --data "data/camera/$task" \
      --variant "$v" --image true --depth true --features false --image-size 96x96 \
      --image-shift 4 --batch-size 64 --steps "$IMAGE_STEPS" --out "$OUT/${task}_camera/$v"
  done
  [ -f "$OUT/${task}_camera/eval.json" ] || exe evaluate --task "$task" \
    --runs "$OUT/${task}_camera" --variants $IMAGE_EVAL --episodes "$EPISODES"
done

exe report "$OUT"/{reach,pick_lift,bimodal}_{state,camera}/eval.json \
  --out docs/results --header "## Results (bash scripts/benchmark.sh, $EPISODES episodes per cell)"
